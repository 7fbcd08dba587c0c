"""Drawing a training batch: frame pairs or frame groups, their augmentation, and the move pairs.

Every draw takes the run's sampler generator (``SamplerState``, checkpointed with the run), so a
resumed run draws exactly the batches an uninterrupted one would. A batch is the frames to encode
once, normalised, and per pair its labels, its task and the rows of its two images.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import torch

from clipft.errors import ConfigError
from clipft.preprocess import normalise_images
from clipft.tasks import TASKS
from clipft.train.config import TrainConfig
from clipft.train.data import TaskFrames, sample_groups, sample_pairs
from clipft.train.moves import Moves, find_moves, load_moves


def derived_seed(seed: int, purpose: str) -> int:
    """A seed for one ``purpose`` of a run (init, split, validation, pairs-<process>) from its seed."""
    import zlib

    return (seed * 1_000_003 + zlib.crc32(purpose.encode())) % (2**63)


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
    tie_target: torch.Tensor | None = None
    """...and the R1 - R2 each is driven to: 0 for moves of the arm alone, gain x the change of y for
    graded move pairs."""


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
        no_ties = bool(cfg.data.tie_pairs) and not len(still)
        if no_ties or (cfg.data.move_pairs and not len(moving)):
            spec = TASKS.get(task.name)
            carried = no_ties and spec is not None and spec.simulator == "rearrange"  # the twins' robots carry it
            advice = (
                "its robot carries its object (a twin), so no move leaves it still: train it without tie pairs "
                "(data.tie_pairs=0; data.move_pairs uses its moves)"
                if carried
                else "record more trials with `clipft collect-moves`"
            )
            raise ConfigError(
                f"data.move_datasets: task {task.name} has {len(still)} moves of the arm alone and {len(moving)} "
                f"moves of the object; {advice}"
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
    move_gain: float = 0.0,
) -> PairBatch:
    """``pairs`` with ``move_pairs`` moving moves added as pairs and ``tie_pairs`` still moves as tie
    pairs; each move's two frames get one augmentation, as a pair's do. With ``move_gain`` > 0 the
    moving moves join the tie pairs instead, with target move_gain x (y after - y before)."""

    def frames_of(before, after):
        images = torch.cat([before, after])
        if shift or brightness:
            images = augment_pairs(images, generator, shift, brightness)
        return normalise_images(images, mean, std)

    images, y1, y2, task_index = [pairs.images], [pairs.y1], [pairs.y2], [pairs.task_index]
    first, second = [pairs.first], [pairs.second]
    offset = len(pairs.images)
    ties = []  # (tasks, frames before, frames after, target)
    if move_pairs:
        tasks, before, after, y_before, y_after = _draw_moves(pools, move_pairs, "moving", generator)
        if move_gain:
            ties.append((tasks, before, after, move_gain * (y_after - y_before)))
        else:
            images.append(frames_of(before, after))
            rows = torch.arange(move_pairs)
            first.append(offset + rows)
            second.append(offset + move_pairs + rows)
            y1.append(y_before)
            y2.append(y_after)
            task_index.append(tasks)
            offset += 2 * move_pairs
    if tie_pairs:
        tasks, before, after, _, _ = _draw_moves(pools, tie_pairs, "still", generator)
        ties.append((tasks, before, after, torch.zeros(tie_pairs, dtype=torch.float64)))
    batch = PairBatch(
        torch.cat(images), torch.cat(y1), torch.cat(y2), torch.cat(task_index), torch.cat(first), torch.cat(second)
    )
    if ties:
        tasks, before, after, target = (torch.cat(parts) for parts in zip(*ties, strict=True))
        rows = torch.arange(len(tasks))
        batch.images = torch.cat([batch.images, frames_of(before, after)])
        batch.tie_task, batch.tie_first, batch.tie_second = tasks, offset + rows, offset + len(tasks) + rows
        batch.tie_target = target
    return batch


def augment_pairs(
    images: torch.Tensor,
    generator: torch.Generator,
    shift: int,
    brightness: float,
    group: torch.Tensor | None = None,
) -> torch.Tensor:
    """The same random shift and brightness for both images of each pair (uint8 (2B, 3, S, S) in and out).

    Rows ``i`` and ``B + i`` are a pair; with ``group`` (the group number of every row, (N,)), all
    rows of one group are alike instead (frame groups). A shift moves the picture by (dy, dx)
    pixels, repeating the edge pixels into the uncovered border; a brightness factor scales the
    pixel values.
    """
    if group is None:
        count = len(images) // 2
        group = torch.arange(count).repeat(2)
    else:
        count = int(group.max()) + 1
    out = images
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


def draw_batch(
    tasks: list[TaskFrames],
    count: int,
    generator: torch.Generator,
    margin: float,
    mean,
    std,
    shift: int = 0,
    brightness: float = 0.0,
    group_size: int = 0,
) -> PairBatch:
    """Sample ``count`` pairs and gather their images and labels from the in-memory frames.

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
        )
    task_index, first, second = sample_pairs(tasks, count, generator, margin)
    images = torch.empty((2 * count, *tasks[0].images.shape[1:]), dtype=torch.uint8)
    y1 = torch.empty(count, dtype=torch.float64)
    y2 = torch.empty(count, dtype=torch.float64)
    for number, task in enumerate(tasks):
        rows = (task_index == number).nonzero().flatten()
        if len(rows):
            images[rows], images[count + rows] = task.images[first[rows]], task.images[second[rows]]
            y1[rows], y2[rows] = task.y[first[rows]], task.y[second[rows]]
    if shift or brightness:
        images = augment_pairs(images, generator, shift, brightness)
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
) -> PairBatch:
    """``draw_batch`` for frame groups: every pair inside each group, those with |y2 - y1| < margin dropped."""
    group_task, frames = sample_groups(tasks, groups, size, generator)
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
    if shift or brightness:
        group = torch.arange(groups).repeat_interleave(size)
        images = augment_pairs(images, generator, shift, brightness, group)
    return PairBatch(normalise_images(images, mean, std), y[first], y[second], task_index, first, second)
