"""``clipft bench collect``: collection speed beside its render-only and physics-only bounds."""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from clipft.bench.common import RateProbe, write_figures
from clipft.workers import call_in_process


def measure_render_and_physics(
    task_name: str, image_size: int, frames: int = 300, steps: int = 3000, view_size: int = 0, view_crop=()
) -> dict:
    """Render-only frames/s and physics-only steps/s of one scene (the collection's step: MetaWorld's
    physics and observation, its reward left for the stored steps), in this process; with
    ``view_size``, the scene renders the view a ``--view-size`` collection stores."""
    from clipft.collect.config import CollectConfig
    from clipft.collect.episodes import collection_scene
    from clipft.sim.metaworld_scene import Variation
    from clipft.tasks import resolve_tasks

    task = resolve_tasks(task_name)[0]
    cfg = CollectConfig(
        task=task_name,
        image_size=image_size,
        episode_steps=steps + 10,
        view_size=view_size,
        view_crop=list(view_crop),
    )
    scene = collection_scene(task, cfg)
    scene.reset(Variation(seed=0, index=0))
    scene.render()  # warm-up: first frame allocates buffers
    start = time.perf_counter()
    for _ in range(frames):
        scene.render()
    render_rate = frames / (time.perf_counter() - start)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps, 4)).astype(np.float32)
    start = time.perf_counter()
    for action in actions:
        scene.step(action, evaluate=False)
    physics_rate = steps / (time.perf_counter() - start)
    scene.close()
    return {"render_only_frames_per_s": render_rate, "physics_only_steps_per_s": physics_rate}


def measure_collect(
    task_name: str,
    image_size: int,
    samples: int,
    workers: int,
    folder: Path,
    episode_steps: int = 400,
    view_size: int = 0,
    view_crop=(),
) -> dict:
    """End-to-end collection into a fresh dataset: wall and steady-state samples/s."""
    from clipft.collect.collector import collect
    from clipft.collect.config import CollectConfig

    output = folder / f"collect-w{workers}-s{episode_steps}"
    probe = RateProbe()
    cfg = CollectConfig(
        task=task_name,
        samples=samples,
        output=str(output),
        image_size=image_size,
        workers=workers,
        episode_steps=episode_steps,
        view_size=view_size,
        view_crop=list(view_crop),
    )
    start = time.perf_counter()
    results = collect(cfg, progress_factory=probe)
    wall = time.perf_counter() - start
    written = sum(result.samples for result in results)
    shutil.rmtree(output, ignore_errors=True)
    return {
        "samples": written,
        "wall_s": wall,
        "wall_samples_per_s": written / wall,
        "steady_samples_per_s": probe.steady_rate(),
    }


@dataclass
class BenchCollectConfig:
    """Collection speed beside its render-only and physics-only bounds.

    Example: clipft bench collect --samples 600
    """

    task: str = "drawer-open"
    """Task to collect (default drawer-open)."""
    samples: int = 1500
    """Samples per end-to-end measurement."""
    image_size: int = 224
    """Camera image size in pixels (square)."""
    view_size: int = 0
    """Collect and render a model's view at this size, as ``clipft collect --view-size`` (0: the whole image)."""
    view_crop: list[int] = field(default_factory=list)
    """With view_size: the view's crop of the camera image, [left, top, right, bottom] (``--view-crop``)."""
    json: Path | None = None
    """Also write the figures to this JSON file."""


def bench_collect(cfg: BenchCollectConfig) -> int:
    """Run the benchmark, print its table (and write --json); 0 when done."""
    from clipft.collect.config import CollectConfig

    CollectConfig(
        task=cfg.task, image_size=cfg.image_size, view_size=cfg.view_size, view_crop=cfg.view_crop
    ).check_view()
    view = {"view_size": cfg.view_size, "view_crop": tuple(cfg.view_crop)}
    figures: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="clipft-bench-") as folder:
        render = partial(measure_render_and_physics, cfg.task, cfg.image_size, **view)
        collect = partial(measure_collect, cfg.task, cfg.image_size, cfg.samples, folder=Path(folder), **view)
        figures["one_core"] = {
            **call_in_process(render, cpus={0}),
            **call_in_process(partial(collect, workers=1), cpus={0}),
            "long_rollouts": call_in_process(partial(collect, workers=1, episode_steps=1000), cpus={0}),
        }
        figures["machine"] = {**render(), "workers_1": collect(workers=1), "workers_2": collect(workers=2)}
    one, machine = figures["one_core"], figures["machine"]
    ratios = {
        "one_core_end_to_end_over_render_only": one["steady_samples_per_s"] / one["render_only_frames_per_s"],
        "one_core_long_rollouts_over_render_only": one["long_rollouts"]["steady_samples_per_s"]
        / one["render_only_frames_per_s"],
        "one_worker_end_to_end_over_render_only": machine["workers_1"]["steady_samples_per_s"]
        / machine["render_only_frames_per_s"],
        "workers_2_over_workers_1": machine["workers_2"]["steady_samples_per_s"]
        / machine["workers_1"]["steady_samples_per_s"],
        "workers_2_over_workers_1_wall": machine["workers_2"]["wall_samples_per_s"]
        / machine["workers_1"]["wall_samples_per_s"],
        "workers_2_over_one_core": machine["workers_2"]["steady_samples_per_s"] / one["steady_samples_per_s"],
    }
    figures["ratios"] = ratios
    figures["settings"] = {
        "task": cfg.task,
        "samples": cfg.samples,
        "image_size": cfg.image_size,
        "view_size": cfg.view_size,
        "view_crop": list(cfg.view_crop),
        "cpus": os.cpu_count(),
    }

    stored = f"{cfg.image_size}x{cfg.image_size}"
    if cfg.view_size:
        stored = f"the {cfg.view_size}-px view of crop {list(cfg.view_crop) or 'all'} of the {stored} image"
    print(f"clipft bench collect: task {cfg.task}, {stored}, {cfg.samples} samples per run, {os.cpu_count()} CPUs")
    print("pinned to one core (one process):")
    print(f"  render only          {one['render_only_frames_per_s']:8.1f} frames/s")
    print(f"  physics only         {one['physics_only_steps_per_s']:8.1f} env steps/s")
    print(
        f"  collect end to end   {one['steady_samples_per_s']:8.1f} samples/s steady ({one['wall_samples_per_s']:.1f} incl. start-up)"
    )
    long = one["long_rollouts"]
    print(
        f"  ... --episode-steps 1000 {long['steady_samples_per_s']:4.1f} samples/s steady ({long['wall_samples_per_s']:.1f} incl. start-up)"
    )
    print("whole machine:")
    print(f"  render only          {machine['render_only_frames_per_s']:8.1f} frames/s")
    print(f"  physics only         {machine['physics_only_steps_per_s']:8.1f} env steps/s")
    for workers in (1, 2):
        run = machine[f"workers_{workers}"]
        print(
            f"  collect --workers {workers}   {run['steady_samples_per_s']:8.1f} samples/s steady ({run['wall_samples_per_s']:.1f} incl. start-up, {run['wall_s']:.1f} s)"
        )
    print("ratios (targets: end to end >= 0.6 x render only; --workers 2 >= 1.7 x one worker):")
    for name, value in ratios.items():
        print(f"  {name:42s} {value:5.2f}")
    write_figures(figures, cfg.json)
    return 0
