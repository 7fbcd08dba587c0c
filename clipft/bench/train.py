"""``clipft bench train``: the trainer's full step beside the model-only forward+backward rate."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

from clipft.bench.common import write_figures
from clipft.errors import ConfigError


def _synthetic_tasks(count: int, frames: int, image_size: int, seed: int = 0):
    """Random uint8 frames standing in for collected data (speed only depends on sizes)."""
    import torch

    from clipft.train.data import TaskFrames

    generator = torch.Generator().manual_seed(seed)
    return [
        TaskFrames(
            name=f"task-{index}",
            t1=f"move the handle {index} towards its goal",
            t2=f"move the handle {index} away from its goal",
            images=torch.randint(0, 256, (frames, 3, image_size, image_size), dtype=torch.uint8, generator=generator),
            y=torch.rand(frames, dtype=torch.float64, generator=generator),
            episodes=torch.arange(frames) // 50,
        )
        for index in range(count)
    ]


def measure_train(architecture: str, pairs: int, steps: int, warmup: int = 1, group_size: int = 0) -> dict:
    """Pairs/s of the trainer's step beside the model-only forward+backward rate, in one process.

    Model only: a fixed, pre-normalised batch on the device, forward + loss + backward +
    optimizer step. Full: the same plus drawing the pairs and gathering and normalising their
    images from in-memory uint8 frames (the trainer's ``draw_batch``), every step. With
    ``group_size`` (``data.group_size``) the 2 x ``pairs`` frames are frame groups and the
    figures count the pairs inside them.
    """
    import torch

    from clipft.models import ModelConfig, load_model
    from clipft.preprocess import image_statistics
    from clipft.train.batches import PromptTable, draw_batch
    from clipft.train.loss import PairEncoder, pair_loss

    torch.manual_seed(0)
    model, _config, image_size, tokenizer = load_model(ModelConfig(architecture=architecture))
    tasks = _synthetic_tasks(6, 400, image_size)
    prompts = PromptTable(tasks, tokenizer)
    mean, std = image_statistics(model)
    encoder = PairEncoder(model).train()
    optimizer = torch.optim.AdamW(model.parameters(), lr=1e-5)
    generator = torch.Generator().manual_seed(0)

    def step(batch) -> None:
        loss, _ = pair_loss(encoder, batch, prompts.tokens, prompts.rows, "cpu", False)
        loss.backward()
        optimizer.step()
        optimizer.zero_grad()

    def draw():
        return draw_batch(tasks, pairs, generator, 0.0, mean, std, group_size=group_size)

    fixed = draw()
    trained = len(fixed.y1)  # pairs a step trains on: ``pairs``, or pairs x (group_size - 1) with frame groups
    for _ in range(warmup):
        step(fixed)
    start = time.perf_counter()
    for _ in range(steps):
        step(fixed)
    model_only = trained * steps / (time.perf_counter() - start)
    start = time.perf_counter()
    for _ in range(steps):
        step(draw())
    elapsed = time.perf_counter() - start
    return {
        "architecture": architecture,
        "pairs_per_step": trained,
        "group_size": group_size,
        "model_only_pairs_per_s": model_only,
        "pairs_per_s": trained * steps / elapsed,
        "steps_per_s": steps / elapsed,
    }


@dataclass
class BenchTrainConfig:
    """Pairs/s of the trainer's step beside the model-only forward+backward rate.

    Example: clipft bench train --architectures clipft-tiny-p16-112 --group-sizes 0,8
    """

    architectures: str = "clipft-tiny-p16-112,ViT-B-32"
    """Comma list of open_clip architectures."""
    pairs: int = 32
    """Pairs per step."""
    steps: int = 0
    """Timed steps per measurement (0: 20 for tiny models, 3 otherwise)."""
    group_sizes: str = "0,8"
    """Comma list of data.group_size values to measure (0: independent pairs, the paper's sampling)."""
    json: Path | None = None
    """Also write the figures to this JSON file."""


def bench_train(cfg: BenchTrainConfig) -> int:
    """Run the benchmark, print its table (and write --json); 0 when done."""
    import torch

    print(
        f"clipft bench train: {cfg.pairs} pairs per step, {torch.get_num_threads()} torch threads, {os.cpu_count()} CPUs"
    )
    results = []
    group_sizes = [int(value) for value in cfg.group_sizes.split(",")]
    for architecture in cfg.architectures.split(","):
        steps = cfg.steps or (20 if architecture.startswith("clipft-tiny") else 3)
        for group_size in group_sizes:
            if group_size and (2 * cfg.pairs) % group_size:
                raise ConfigError(f"--group-sizes: {group_size} does not divide the {2 * cfg.pairs} frames of a step")
            result = measure_train(architecture, cfg.pairs, steps, group_size=group_size)
            result["ratio"] = result["pairs_per_s"] / result["model_only_pairs_per_s"]
            results.append(result)
            sampling = f"groups of {group_size}" if group_size else "pairs"
            print(
                f"  {architecture:22s} {sampling:12s} {result['pairs_per_step']:4d} pairs/step   "
                f"model only {result['model_only_pairs_per_s']:7.1f} pairs/s   "
                f"full step {result['pairs_per_s']:7.1f} pairs/s ({result['steps_per_s']:.2f} steps/s)   "
                f"ratio {result['ratio']:.2f} (target >= 0.9)"
            )
    write_figures(results, cfg.json)
    return 0
