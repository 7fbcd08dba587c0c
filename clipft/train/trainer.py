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
from clipft.preprocess import image_statistics
from clipft.train.batches import (
    PromptTable,
    SamplerState,
    add_moves,
    derived_seed,
    draw_batch,
    move_pools,
)
from clipft.train.config import TrainConfig
from clipft.train.data import load_task_frames, split_by_episode
from clipft.train.loss import PairEncoder, pair_loss
from clipft.train.moves import find_moves, load_moves
from clipft.train.run_folder import MetricsFile, prepare_run_folder, save_checkpoint, save_config
from clipft.train.validation import evaluate_moves, evaluate_text_accuracy, flat_move_metrics, validation_pairs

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


def mix_with_initial(model, cfg: TrainConfig) -> None:
    """WiSE-FT in place: every floating-point weight becomes (1 - w) x the initial model's + w x its own,
    w = ``cfg.wise_ft``; the initial model is ``cfg.model`` loaded again (a pretrained source)."""
    from clipft.models import load_model

    initial = load_model(cfg.model)[0].state_dict()
    weight = cfg.wise_ft
    with torch.no_grad():
        for name, tensor in model.state_dict().items():
            if tensor.is_floating_point():
                start = initial[name].to(tensor.device, torch.float32)
                tensor.copy_(((1 - weight) * start + weight * tensor.float()).to(tensor.dtype))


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
    torch.manual_seed(derived_seed(cfg.seed, "init"))
    model, model_config, image_size, tokenizer = load_model(cfg.model)
    frames = load_task_frames(
        cfg.data.datasets,
        image_size,
        cfg.data.tasks or None,
        cfg.data.frame_stride,
        image_crop_of(cfg.model),
        out_of_view_label=cfg.data.out_of_view_label,
    )
    split_generator = torch.Generator().manual_seed(derived_seed(cfg.seed, "split"))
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
        # accelerate's trackers: RUN/metrics.jsonl always, RUN/tensorboard with tensorboard: true (main process only)
        log_with=[MetricsFile(run), *(["tensorboard"] if cfg.tensorboard else [])],
        project_dir=str(run),
    )
    micro_pairs = cfg.pairs_per_step // (cfg.gradient_accumulation * accelerator.num_processes)
    if micro_pairs < 1:
        raise ConfigError(f"pairs_per_step {cfg.pairs_per_step} is smaller than gradient_accumulation x processes")
    optimizer = torch.optim.AdamW(
        _parameter_groups(model, cfg.weight_decay), lr=cfg.learning_rate, betas=(0.9, 0.98), eps=1e-6
    )
    scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, _schedule(cfg.warmup_steps, cfg.steps))
    encoder, optimizer, scheduler = accelerator.prepare(PairEncoder(model), optimizer, scheduler)
    sampler = SamplerState(derived_seed(cfg.seed, f"pairs-{accelerator.process_index}"))
    accelerator.register_for_checkpointing(sampler)
    if checkpoint is not None:
        accelerator.load_state(str(checkpoint))
    if accelerator.is_main_process:  # on resume too: the export settings may have changed (EXPORT_SETTINGS)
        save_config(cfg, run / "config.yaml")
    unwrapped = accelerator.unwrap_model(encoder).clip
    mean, std = image_statistics(unwrapped)
    device = accelerator.device
    tokens = prompts.tokens.to(device)
    text_rows = prompts.rows.to(device)

    progress = (progress_factory or tqdm)(
        total=cfg.steps, initial=sampler.step, desc="train", unit="step", disable=not accelerator.is_main_process
    )
    accelerator.init_trackers("tensorboard")  # the tensorboard tracker's folder name under RUN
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
                        cfg.data.move_gain,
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
                    "loss": float(loss.detach()),
                    "lr": scheduler.get_last_lr()[0],
                    "pairs_per_s": window_pairs / elapsed,
                    "logit_scale": float(scale.detach()),
                }
                progress.set_postfix(loss=f"{row['loss']:.3f}", pairs_per_s=f"{row['pairs_per_s']:.0f}")
                accelerator.log(row, step=step)
            if validation and (step % cfg.eval_every == 0 or step == cfg.steps):
                accuracy = evaluate_text_accuracy(unwrapped, validation_tasks, validation, prompts, mean, std, device)
                accelerator.log({f"accuracy/{name}": value for name, value in accuracy.items()}, step=step)
            if held_out_moves and (step % cfg.eval_every == 0 or step == cfg.steps):
                move_metrics = evaluate_moves(unwrapped, held_out_moves, mean, std, device)
                accelerator.log(flat_move_metrics(move_metrics), step=step)
            if step % cfg.checkpoint_every == 0 or step == cfg.steps:
                save_checkpoint(accelerator, run, step, cfg.keep_checkpoints)
            if step % cfg.log_every == 0 or step % cfg.eval_every == 0 or step % cfg.checkpoint_every == 0:
                window_start, window_pairs = time.perf_counter(), 0  # pairs/s measures training only
        if stop and sampler.step < cfg.steps:
            save_checkpoint(accelerator, run, sampler.step, cfg.keep_checkpoints)
    progress.close()
    for tracker in accelerator.trackers:  # not end_training(): that also ends a distributed run's process group
        tracker.finish()
    complete = sampler.step >= cfg.steps
    export = None
    if complete and accelerator.is_main_process:
        signal_gains = None
        if cfg.wise_ft < 1 or cfg.signal_scale < 1:  # the checkpoints keep the trained weights
            if cfg.wise_ft < 1:  # the export holds the mix
                mix_with_initial(unwrapped, cfg)
            if cfg.signal_scale < 1:
                from clipft.train.signal_scale import scale_signal

                signal_gains = scale_signal(unwrapped, tokenizer, train_tasks, cfg.signal_scale)
            accuracy = {}
            if held_out_moves:
                move_metrics = evaluate_moves(unwrapped, held_out_moves, mean, std, device)
        if validation and not accuracy:
            accuracy = evaluate_text_accuracy(unwrapped, validation_tasks, validation, prompts, mean, std, device)
        from clipft.train.export import export_run

        export = export_run(unwrapped, model_config, cfg, run, train_tasks, accuracy, signal_gains)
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
