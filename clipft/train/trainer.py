"""``train(cfg)``: the contrastive fine-tune of paper Algorithm 1 (second half), with accelerate.

Each optimizer step draws ``pairs_per_step`` frame pairs of one task each, encodes both images
of every pair in one batched forward and the run's fixed prompts once, and takes the paper's
feature-difference loss (``clipft.train.loss``). Checkpoints hold the model, optimizer,
scheduler, RNG and sampler state, so ``--resume`` continues exactly: a run stopped and resumed
ends with the same weights as an uninterrupted one. Ctrl-C saves a checkpoint first; a kill
(kill -9) loses only the steps after the last checkpoint (``clipft.train.run_folder``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from pathlib import Path

import torch

from clipft.errors import ConfigError
from clipft.interrupt import StopRequest
from clipft.preprocess import encode_frames, image_statistics, normalise_images
from clipft.scoring import similarity_difference, text_accuracy
from clipft.train.config import TrainConfig
from clipft.train.data import TaskFrames, load_task_frames, sample_groups, sample_pairs, split_by_episode
from clipft.train.loss import feature_difference_loss, in_batch_loss, pair_targets
from clipft.train.moves import Moves, find_moves, load_moves, move_margins, move_signal_metrics
from clipft.train.run_folder import METRICS, append_metrics, prepare_run_folder, save_checkpoint, save_config

EXPORT = "export"


@dataclass
class TrainResult:
    run: Path
    step: int
    complete: bool
    accuracy: dict[str, float]
    export: Path | None
    model: object = None
    """The trained (unwrapped) open_clip model."""
    move_metrics: dict = dataclasses.field(default_factory=dict)
    """The move signal measure per task on ``data.validation_moves`` at the end (``move_signal_metrics``)."""


class SamplerState:
    """The pair sampler's generator, checkpointed with accelerate's ``register_for_checkpointing``."""

    def __init__(self, seed: int):
        self.generator = torch.Generator().manual_seed(seed)
        self.step = 0

    def state_dict(self) -> dict:
        return {"generator": self.generator.get_state(), "step": self.step}

    def load_state_dict(self, state: dict) -> None:
        self.generator.set_state(state["generator"])
        self.step = int(state["step"])


def _seed(seed: int, purpose: str) -> int:
    import zlib

    return (seed * 1_000_003 + zlib.crc32(purpose.encode())) % (2**63)


class PromptTable:
    """The run's distinct prompts, tokenized once, and each task's (T1, T2) rows in it."""

    def __init__(self, tasks: list[TaskFrames], tokenizer):
        self.texts: list[str] = []
        rows = []
        for task in tasks:
            pair = []
            for text in (task.t1, task.t2):
                if text not in self.texts:
                    self.texts.append(text)
                pair.append(self.texts.index(text))
            rows.append(pair)
        self.rows = torch.tensor(rows, dtype=torch.int64)  # (tasks, 2)
        self.tokens = tokenizer(self.texts)


def validation_pairs(tasks: list[TaskFrames], count: int, seed: int) -> dict[str, tuple[torch.Tensor, torch.Tensor]]:
    """Fixed random validation pairs per task (the same at every evaluation of a run)."""
    generator = torch.Generator().manual_seed(_seed(seed, "validation"))
    pairs = {}
    for task in tasks:
        _, first, second = sample_pairs([task], count, generator)
        pairs[task.name] = (first, second)
    return pairs


@torch.no_grad()
def evaluate_text_accuracy(
    model, tasks: list[TaskFrames], pairs: dict, prompts: PromptTable, mean, std, device
) -> dict[str, float]:
    """Held-out text accuracy A per task (paper eq. for A) on fixed validation pairs."""
    was_training = model.training
    model.eval()
    text_features = model.encode_text(prompts.tokens.to(device)).float().cpu()
    accuracy = {}
    for number, task in enumerate(tasks):
        first, second = pairs[task.name]
        used = torch.unique(torch.cat([first, second]))
        features = torch.zeros(len(task), text_features.shape[1])
        features[used] = encode_frames(model, task.images[used], mean, std, device)
        accuracy[task.name] = text_accuracy(
            features[first], features[second], text_features[prompts.rows[number]], task.y[first], task.y[second]
        )
    model.train(was_training)
    return accuracy


MOVE_METRICS_LOGGED = ("agreement", "still_abs_median", "still_to_moving", "progress_correlation")
"""The move signal measures logged at every evaluation (``move_signal_metrics``), as moves/<task>/<name>."""


@torch.no_grad()
def evaluate_moves(model, held_out: list, mean, std, device) -> dict[str, dict]:
    """The move signal measure per task (``move_signal_metrics``) on held-out (frames, moves, tokens)."""
    was_training = model.training
    model.eval()
    metrics = {}
    for frames, moves, tokens in held_out:
        text_features = model.encode_text(tokens.to(device)).float().cpu()
        margin = move_margins(
            lambda images: encode_frames(model, images, mean, std, device), frames, moves, text_features
        )
        metrics[frames.name] = move_signal_metrics(margin, moves)
    model.train(was_training)
    return metrics


def flat_move_metrics(metrics: dict[str, dict]) -> dict[str, float]:
    """The logged measures as one metrics row: {moves/<task>/<name>: value}."""
    return {
        f"moves/{task}/{name}": values[name]
        for task, values in metrics.items()
        for name in MOVE_METRICS_LOGGED
        if values.get(name) is not None
    }


@dataclass
class PairBatch:
    """One micro-batch: the frames to encode and, per pair, its labels, task and images.

    Pair i is images[first[i]], images[second[i]]: for independent pairs the images are both
    images of every pair stacked (first images, then second images), for frame groups the groups.
    """

    images: torch.Tensor
    """Normalised float (N, 3, S, S)."""
    y1: torch.Tensor
    y2: torch.Tensor
    task_index: torch.Tensor
    first: torch.Tensor
    second: torch.Tensor
    tie_task: torch.Tensor | None = None
    """Tie pairs (``data.tie_pairs``), after the pairs' frames in ``images``: their tasks, (T,)..."""
    tie_first: torch.Tensor | None = None
    """...and the rows of their frames before and after the move in ``images``."""
    tie_second: torch.Tensor | None = None


@dataclass
class MovePool:
    """One training task's controller moves (``data.move_datasets``): frames and which moves to draw."""

    frames: TaskFrames
    still: Moves
    """Moves of the arm alone (the tie pairs)."""
    moving: Moves
    """Moves that changed the distance (the move pairs)."""


def move_pools(cfg: TrainConfig, tasks: list[TaskFrames], image_size: int, crop) -> list[MovePool] | None:
    """The moves of ``data.move_datasets``, one pool per training task (None without move datasets)."""
    if not cfg.data.move_datasets:
        return None
    loaded = {frames.name: frames for frames in load_moves(cfg.data.move_datasets, image_size, crop=crop)}
    pools = []
    for task in tasks:
        frames = loaded.get(task.name)
        if frames is None or (frames.t1, frames.t2) != (task.t1, task.t2):
            raise ConfigError(
                f"data.move_datasets: no moves of task {task.name} with its texts (found: {', '.join(loaded) or 'none'})"
            )
        moves = find_moves(frames)
        still = _select(moves, moves.still)
        moving = _select(moves, moves.changed)
        if (cfg.data.tie_pairs and not len(still)) or (cfg.data.move_pairs and not len(moving)):
            raise ConfigError(
                f"data.move_datasets: task {task.name} has {len(still)} moves of the arm alone and {len(moving)} "
                "moves of the object; record more trials with `clipft collect-moves`"
            )
        pools.append(MovePool(frames, still, moving))
    return pools


def _select(moves: Moves, mask) -> Moves:
    rows = torch.from_numpy(mask.nonzero()[0])
    return dataclasses.replace(
        moves,
        **{
            name: value[rows] if isinstance(value, torch.Tensor) else value[rows.numpy()]
            for name, value in vars(moves).items()
        },
    )


def _draw_moves(pools: list[MovePool], count: int, kind: str, generator: torch.Generator):
    """``count`` moves of ``kind`` (still or moving): (task index, frames before (count, 3, S, S),
    frames after, y before, y after)."""
    task_index = torch.randint(len(pools), (count,), generator=generator)
    shape = pools[0].frames.images.shape[1:]
    before, after = torch.empty((count, *shape), dtype=torch.uint8), torch.empty((count, *shape), dtype=torch.uint8)
    y_before, y_after = torch.empty(count, dtype=torch.float64), torch.empty(count, dtype=torch.float64)
    for number, pool in enumerate(pools):
        rows = (task_index == number).nonzero().flatten()
        if len(rows):
            moves = getattr(pool, kind)
            chosen = torch.randint(len(moves), (len(rows),), generator=generator)
            first, second = moves.before[chosen], moves.after[chosen]
            before[rows], after[rows] = pool.frames.images[first], pool.frames.images[second]
            y_before[rows], y_after[rows] = pool.frames.y[first], pool.frames.y[second]
    return task_index, before, after, y_before, y_after


def add_moves(
    pairs: PairBatch,
    pools: list[MovePool],
    tie_pairs: int,
    move_pairs: int,
    generator: torch.Generator,
    mean,
    std,
    shift: int = 0,
    brightness: float = 0.0,
) -> PairBatch:
    """``pairs`` with ``move_pairs`` moving moves added as pairs and ``tie_pairs`` still moves as tie
    pairs; each move's two frames get one augmentation, as a pair's do."""

    def frames_of(before, after):
        images = torch.cat([before, after])
        if shift or brightness:
            images = augment_pairs(images, generator, shift, brightness)
        return normalise_images(images, mean, std)

    images, y1, y2, task_index = [pairs.images], [pairs.y1], [pairs.y2], [pairs.task_index]
    first, second = [pairs.first], [pairs.second]
    offset = len(pairs.images)
    if move_pairs:
        tasks, before, after, y_before, y_after = _draw_moves(pools, move_pairs, "moving", generator)
        images.append(frames_of(before, after))
        rows = torch.arange(move_pairs)
        first.append(offset + rows)
        second.append(offset + move_pairs + rows)
        y1.append(y_before)
        y2.append(y_after)
        task_index.append(tasks)
        offset += 2 * move_pairs
    batch = PairBatch(
        torch.cat(images), torch.cat(y1), torch.cat(y2), torch.cat(task_index), torch.cat(first), torch.cat(second)
    )
    if tie_pairs:
        tasks, before, after, _, _ = _draw_moves(pools, tie_pairs, "still", generator)
        rows = torch.arange(tie_pairs)
        batch.images = torch.cat([batch.images, frames_of(before, after)])
        batch.tie_task, batch.tie_first, batch.tie_second = tasks, offset + rows, offset + tie_pairs + rows
    return batch


def augment_pairs(
    images: torch.Tensor,
    generator: torch.Generator,
    shift: int,
    brightness: float,
    flippable: torch.Tensor | None = None,
    group: torch.Tensor | None = None,
) -> torch.Tensor:
    """The same random shift, brightness and mirroring for both images of each pair (uint8 (2B, 3, S, S) in and out).

    Rows ``i`` and ``B + i`` are a pair; with ``group`` (the group number of every row, (N,)), all
    rows of one group are alike instead (frame groups). A shift moves the picture by (dy, dx)
    pixels, repeating the edge pixels into the uncovered border; a brightness factor scales the
    pixel values; pairs (groups) marked in ``flippable`` (bool) are mirrored left-right with probability 0.5.
    """
    if group is None:
        count = len(images) // 2
        group = torch.arange(count).repeat(2)
    else:
        count = int(group.max()) + 1
    out = images
    if flippable is not None and bool(flippable.any()):
        flip = flippable & (torch.rand(count, generator=generator) < 0.5)
        rows = flip[group].nonzero().flatten()
        out = out.clone()
        out[rows] = out[rows].flip(-1)
    if shift > 0:
        size = images.shape[-1]
        padded = torch.nn.functional.pad(out.float(), (shift, shift, shift, shift), mode="replicate").to(torch.uint8)
        offsets = torch.randint(0, 2 * shift + 1, (count, 2), generator=generator)[group].tolist()
        out = torch.empty_like(images)
        for index, (dy, dx) in enumerate(offsets):
            out[index] = padded[index, :, dy : dy + size, dx : dx + size]
    if brightness > 0:
        factors = 1 + brightness * (2 * torch.rand(count, generator=generator) - 1)
        out = (out.float() * factors[group].view(-1, 1, 1, 1)).round_().clamp_(0, 255).to(torch.uint8)
    return out


def _check_task_names(option: str, names, frames: list[TaskFrames]) -> None:
    """A ConfigError if ``option`` names a task the datasets do not hold."""
    unknown = sorted(set(names) - {task.name for task in frames})
    if unknown:
        raise ConfigError(
            f"{option} names {', '.join(unknown)}, but the datasets hold {', '.join(task.name for task in frames)}"
        )


def draw_batch(
    tasks: list[TaskFrames],
    count: int,
    generator: torch.Generator,
    margin: float,
    mean,
    std,
    shift: int = 0,
    brightness: float = 0.0,
    near_fraction: float = 0.0,
    near_window: int = 4,
    flip_tasks: torch.Tensor | None = None,
    task_weights: torch.Tensor | None = None,
    group_size: int = 0,
) -> PairBatch:
    """Sample ``count`` pairs and gather their images and labels from the in-memory frames.

    ``flip_tasks`` (bool, one per task) marks the tasks whose pairs may be mirrored left-right;
    ``task_weights`` (one per task) makes a task's share of the pairs proportional to its weight.
    With ``group_size`` k > 0 the batch is 2 x count frames in groups of k frames of one task,
    and its pairs are all k(k-1)/2 pairs inside each group (option ``data.group_size``)."""
    if group_size:
        return _draw_groups(
            tasks,
            2 * count // group_size,
            group_size,
            generator,
            margin,
            mean,
            std,
            shift,
            brightness,
            flip_tasks,
            task_weights,
        )
    task_index, first, second = sample_pairs(tasks, count, generator, margin, near_fraction, near_window, task_weights)
    images = torch.empty((2 * count, *tasks[0].images.shape[1:]), dtype=torch.uint8)
    y1 = torch.empty(count, dtype=torch.float64)
    y2 = torch.empty(count, dtype=torch.float64)
    for number, task in enumerate(tasks):
        rows = (task_index == number).nonzero().flatten()
        if len(rows):
            images[rows], images[count + rows] = task.images[first[rows]], task.images[second[rows]]
            y1[rows], y2[rows] = task.y[first[rows]], task.y[second[rows]]
    flippable = None if flip_tasks is None else flip_tasks[task_index]
    if shift or brightness or flippable is not None:
        images = augment_pairs(images, generator, shift, brightness, flippable)
    pair = torch.arange(count)
    return PairBatch(normalise_images(images, mean, std), y1, y2, task_index, pair, count + pair)


def _draw_groups(
    tasks: list[TaskFrames],
    groups: int,
    size: int,
    generator: torch.Generator,
    margin: float,
    mean,
    std,
    shift: int,
    brightness: float,
    flip_tasks: torch.Tensor | None,
    task_weights: torch.Tensor | None,
) -> PairBatch:
    """``draw_batch`` for frame groups: every pair inside each group, those with |y2 - y1| < margin dropped."""
    group_task, frames = sample_groups(tasks, groups, size, generator, task_weights)
    images = torch.empty((groups * size, *tasks[0].images.shape[1:]), dtype=torch.uint8)
    y = torch.empty(groups * size, dtype=torch.float64)
    for row, number in enumerate(group_task.tolist()):
        images[row * size : (row + 1) * size] = tasks[number].images[frames[row]]
        y[row * size : (row + 1) * size] = tasks[number].y[frames[row]]
    inside = torch.triu_indices(size, size, 1)  # (2, k(k-1)/2)
    offsets = (torch.arange(groups) * size)[:, None]
    first, second = (offsets + inside[0]).flatten(), (offsets + inside[1]).flatten()
    task_index = group_task.repeat_interleave(inside.shape[1])
    if margin > 0:
        keep = (y[second] - y[first]).abs() >= margin
        if not bool(keep.any()):
            raise ConfigError(f"no pair of a batch's frame groups has |y2 - y1| >= data.pair_margin={margin}; lower it")
        first, second, task_index = first[keep], second[keep], task_index[keep]
    flippable = None if flip_tasks is None else flip_tasks[group_task]
    if shift or brightness or flippable is not None:
        group = torch.arange(groups).repeat_interleave(size)
        images = augment_pairs(images, generator, shift, brightness, flippable, group)
    return PairBatch(normalise_images(images, mean, std), y[first], y[second], task_index, first, second)


class PairEncoder(torch.nn.Module):
    """CLIP's unnormalised image and text features in one forward (what accelerate/DDP wrap).

    open_clip's own forward normalises the features; the paper's loss needs h2 - h1 of the
    raw image features, and a wrapped forward is what keeps gradient sync correct under DDP.
    """

    def __init__(self, clip):
        super().__init__()
        self.clip = clip

    def forward(self, images: torch.Tensor, tokens: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        return self.clip.encode_image(images), self.clip.encode_text(tokens), self.clip.logit_scale.exp()


def pair_loss(
    encoder,
    pairs: PairBatch,
    tokens: torch.Tensor,
    text_rows: torch.Tensor,
    device,
    in_batch_negatives: bool,
    tie_weight: float = 0.0,
):
    """Encode every image of the batch in one forward and the prompts once; return (loss, logit scale).

    With tie pairs the loss adds ``tie_weight`` x the mean of (R1 - R2)^2 over them: moves of the
    arm alone, whose true answer is neither text."""
    features, text_features, scale = encoder(pairs.images.to(device, non_blocking=True), tokens)
    features1, features2 = features[pairs.first.to(device)], features[pairs.second.to(device)]
    targets = pair_targets(pairs.y1, pairs.y2).to(device)
    pair_rows = text_rows[pairs.task_index.to(device)]
    if in_batch_negatives:
        positive = pair_rows.gather(1, targets[:, None]).squeeze(1)
        negative = pair_rows.gather(1, (1 - targets)[:, None]).squeeze(1)
        loss = in_batch_loss(features1, features2, text_features, positive, negative, scale)
    else:
        loss = feature_difference_loss(features1, features2, text_features[pair_rows], targets, scale)
    if pairs.tie_task is not None:
        margin = similarity_difference(
            features[pairs.tie_second.to(device)],
            features[pairs.tie_first.to(device)],
            text_features[text_rows[pairs.tie_task.to(device)]],
        )
        loss = loss + tie_weight * margin.pow(2).mean()
    return loss, scale


def _parameter_groups(model, weight_decay: float) -> list[dict]:
    decay, no_decay = [], []
    for name, parameter in model.named_parameters():
        if not parameter.requires_grad:
            continue
        exclude = parameter.ndim < 2 or "logit_scale" in name or "embedding" in name or name.endswith("bias")
        (no_decay if exclude else decay).append(parameter)
    return [{"params": decay, "weight_decay": weight_decay}, {"params": no_decay, "weight_decay": 0.0}]


def _schedule(warmup: int, total: int):
    def factor(step: int) -> float:
        if step < warmup:
            return (step + 1) / warmup
        progress = (step - warmup) / max(1, total - warmup)
        return 0.5 * (1 + math.cos(math.pi * min(1.0, progress)))

    return factor


def train(cfg: TrainConfig, progress_factory=None) -> TrainResult:
    """Fine-tune ``cfg.model`` on ``cfg.data``; see the module docstring."""
    cfg.validate()
    run = Path(cfg.output)
    checkpoint = prepare_run_folder(cfg)

    from accelerate import Accelerator
    from tqdm import tqdm

    from clipft.models import image_crop_of, load_model

    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    torch.manual_seed(_seed(cfg.seed, "init"))
    model, model_config, image_size, tokenizer = load_model(cfg.model)
    frames = load_task_frames(
        cfg.data.datasets, image_size, cfg.data.tasks or None, cfg.data.frame_stride, image_crop_of(cfg.model)
    )
    _check_task_names("data.augment_flip_tasks", cfg.data.augment_flip_tasks, frames)
    flip_tasks = (
        torch.tensor([task.name in cfg.data.augment_flip_tasks for task in frames])
        if cfg.data.augment_flip_tasks
        else None
    )
    _check_task_names("data.task_weights", cfg.data.task_weights, frames)
    task_weights = (
        torch.tensor([cfg.data.task_weights.get(task.name, 1.0) for task in frames], dtype=torch.float64)
        if cfg.data.task_weights
        else None
    )
    split_generator = torch.Generator().manual_seed(_seed(cfg.seed, "split"))
    splits = [split_by_episode(task, cfg.data.validation_fraction, split_generator) for task in frames]
    del frames  # the split parts are copies: free the whole before training
    train_tasks = [train_part for train_part, _ in splits]
    validation_tasks = [held_out for _, held_out in splits if held_out is not None]
    needed = max(2, cfg.data.group_size)  # a pair, or a frame group of distinct frames
    for task in train_tasks:
        if len(task) < needed:
            what = "two" if needed == 2 else f"data.group_size={needed}"
            raise ConfigError(f"task {task.name}: fewer than {what} training frames after the episode split")
    prompts = PromptTable(train_tasks, tokenizer)
    validation = validation_pairs(validation_tasks, cfg.data.validation_pairs, cfg.seed) if validation_tasks else {}
    pools = move_pools(cfg, train_tasks, image_size, image_crop_of(cfg.model))
    held_out_moves = [
        (frames, find_moves(frames), tokenizer([frames.t1, frames.t2]))
        for frames in (
            load_moves(cfg.data.validation_moves, image_size, crop=image_crop_of(cfg.model))
            if cfg.data.validation_moves
            else []
        )
    ]

    accelerator = Accelerator(
        cpu=cfg.cpu,
        mixed_precision=cfg.mixed_precision,
        gradient_accumulation_steps=cfg.gradient_accumulation,
        step_scheduler_with_optimizer=False,  # one schedule step per optimizer step, whatever the process count
    )
    micro_pairs = cfg.pairs_per_step // (cfg.gradient_accumulation * accelerator.num_processes)
    if micro_pairs < 1:
        raise ConfigError(f"pairs_per_step {cfg.pairs_per_step} is smaller than gradient_accumulation x processes")
    optimizer = torch.optim.AdamW(
        _parameter_groups(model, cfg.weight_decay), lr=cfg.learning_rate, betas=(0.9, 0.98), eps=1e-6
    )
    scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, _schedule(cfg.warmup_steps, cfg.steps))
    encoder, optimizer, scheduler = accelerator.prepare(PairEncoder(model), optimizer, scheduler)
    sampler = SamplerState(_seed(cfg.seed, f"pairs-{accelerator.process_index}"))
    accelerator.register_for_checkpointing(sampler)
    if checkpoint is not None:
        accelerator.load_state(str(checkpoint))
    elif accelerator.is_main_process:
        save_config(cfg, run / "config.yaml")
    unwrapped = accelerator.unwrap_model(encoder).clip
    mean, std = image_statistics(unwrapped)
    device = accelerator.device
    tokens = prompts.tokens.to(device)
    text_rows = prompts.rows.to(device)

    progress = (progress_factory or tqdm)(
        total=cfg.steps, initial=sampler.step, desc="train", unit="step", disable=not accelerator.is_main_process
    )
    metrics_file = run / METRICS
    tensorboard = _tensorboard_writer(cfg, run, accelerator)
    accuracy: dict[str, float] = {}
    move_metrics: dict[str, dict] = {}
    window_start, window_pairs = time.perf_counter(), 0
    stop = StopRequest()
    with stop:
        while sampler.step < cfg.steps and not stop:
            for _micro in range(cfg.gradient_accumulation):
                pairs = draw_batch(
                    train_tasks,
                    micro_pairs,
                    sampler.generator,
                    cfg.data.pair_margin,
                    mean,
                    std,
                    cfg.data.augment_shift,
                    cfg.data.augment_brightness,
                    cfg.data.near_pairs,
                    cfg.data.near_window,
                    flip_tasks,
                    task_weights,
                    cfg.data.group_size,
                )
                if pools is not None:
                    pairs = add_moves(
                        pairs,
                        pools,
                        cfg.data.tie_pairs // cfg.gradient_accumulation,
                        cfg.data.move_pairs // cfg.gradient_accumulation,
                        sampler.generator,
                        mean,
                        std,
                        cfg.data.augment_shift,
                        cfg.data.augment_brightness,
                    )
                with accelerator.accumulate(encoder), accelerator.autocast():
                    loss, scale = pair_loss(
                        encoder, pairs, tokens, text_rows, device, cfg.data.in_batch_negatives, cfg.data.tie_weight
                    )
                    accelerator.backward(loss)
                    optimizer.step()  # a no-op until the last micro-step (accelerate's accumulation)
                    optimizer.zero_grad()
                window_pairs += len(pairs.y1) * accelerator.num_processes
            scheduler.step()
            with torch.no_grad():
                unwrapped.logit_scale.clamp_(0, math.log(100))  # as CLIP
            sampler.step += 1
            progress.update(1)
            step = sampler.step
            if step % cfg.log_every == 0 or step == cfg.steps:
                elapsed = time.perf_counter() - window_start
                row = {
                    "step": step,
                    "loss": float(loss.detach()),
                    "lr": scheduler.get_last_lr()[0],
                    "pairs_per_s": window_pairs / elapsed,
                    "logit_scale": float(scale.detach()),
                }
                progress.set_postfix(loss=f"{row['loss']:.3f}", pairs_per_s=f"{row['pairs_per_s']:.0f}")
                _append_metrics(metrics_file, row, accelerator, tensorboard)
            if validation and (step % cfg.eval_every == 0 or step == cfg.steps):
                accuracy = evaluate_text_accuracy(unwrapped, validation_tasks, validation, prompts, mean, std, device)
                _append_metrics(
                    metrics_file,
                    {"step": step, **{f"accuracy/{name}": value for name, value in accuracy.items()}},
                    accelerator,
                    tensorboard,
                )
            if held_out_moves and (step % cfg.eval_every == 0 or step == cfg.steps):
                move_metrics = evaluate_moves(unwrapped, held_out_moves, mean, std, device)
                _append_metrics(
                    metrics_file, {"step": step, **flat_move_metrics(move_metrics)}, accelerator, tensorboard
                )
            if step % cfg.checkpoint_every == 0 or step == cfg.steps:
                save_checkpoint(accelerator, run, step, cfg.keep_checkpoints)
            if step % cfg.log_every == 0 or step % cfg.eval_every == 0 or step % cfg.checkpoint_every == 0:
                window_start, window_pairs = time.perf_counter(), 0  # pairs/s measures training only
        if stop and sampler.step < cfg.steps:
            save_checkpoint(accelerator, run, sampler.step, cfg.keep_checkpoints)
    progress.close()
    if tensorboard is not None:
        tensorboard.close()
    complete = sampler.step >= cfg.steps
    export = None
    if complete and accelerator.is_main_process:
        if validation and not accuracy:
            accuracy = evaluate_text_accuracy(unwrapped, validation_tasks, validation, prompts, mean, std, device)
        from clipft.train.export import export_run

        export = export_run(unwrapped, model_config, cfg, run, train_tasks, accuracy)
    accelerator.wait_for_everyone()
    return TrainResult(
        run=run,
        step=sampler.step,
        complete=complete,
        accuracy=accuracy,
        export=export,
        model=unwrapped,
        move_metrics=move_metrics,
    )


def _append_metrics(path: Path, row: dict, accelerator, tensorboard=None) -> None:
    if not accelerator.is_main_process:
        return
    append_metrics(path.parent, row)
    if tensorboard is not None:
        for key, value in row.items():
            if key != "step":
                tensorboard.add_scalar(key, value, row["step"])


def _tensorboard_writer(cfg: TrainConfig, run: Path, accelerator):
    """A tensorboard SummaryWriter in RUN/tensorboard when asked for (needs the tensorboard package)."""
    if not cfg.tensorboard or not accelerator.is_main_process:
        return None
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError as error:
        raise ConfigError("tensorboard: true needs the tensorboard package (pip install tensorboard)") from error
    return SummaryWriter(str(run / "tensorboard"))
