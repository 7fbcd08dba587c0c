"""``clipft bench eval``: closed-loop control steps/s beside render + physics and the encoder alone."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from clipft.bench.common import write_figures


def _timed_trials(world, scorer, variations, steps, task, rng) -> tuple[float, float]:
    """(wall, CPU) seconds of one ``run_trials`` batch (CPU: this process, GL threads included)."""
    from clipft.control.closed_loop import run_trials
    from clipft.control.controller import ControllerConfig

    wall, cpu = time.perf_counter(), time.process_time()
    run_trials(world, scorer, variations, steps, task.success_distance, ControllerConfig(), rng)
    return time.perf_counter() - wall, time.process_time() - cpu


def measure_eval(
    architecture: str,
    task_name: str,
    trials: int,
    steps: int,
    image_size: int = 224,
    substeps: int = 8,
    repeats: int = 3,
    image_crop: tuple[int, ...] = (),
) -> dict:
    """Closed-loop control steps/s with a CLIP scorer beside its two bounds, in one process.

    Render + physics only: the same K lockstep scenes stepped with random commands and rendered
    every step, no scoring. Encoder only: the model's batched image forward on a fixed,
    preprocessed batch of K images (one image per trial per control step). Full: ``run_trials``
    with the CLIP scorer (render, preprocess, one batched forward, controller, physics), on the
    reference path (the whole camera image, cropped and resized) and on the fast path (the
    model's view rendered directly, simplified meshes), ``repeats`` times each, alternating
    which goes first; rates are medians, the speedup the median of the repeats' ratios.
    The Goal oracle's rate (no rendering) is measured too. ``image_crop``: the model's crop of the
    camera image (``model.image_crop``; the six-task recipe's model sees [56, 28, 224, 196]).
    """
    import torch

    from clipft.control.clip_scorer import ClipScorer
    from clipft.control.closed_loop import GoalScorer, run_trials
    from clipft.control.controller import ControllerConfig
    from clipft.control.sim_world import FAST_MESH_CELL, SimWorld, model_view
    from clipft.models import ModelConfig, load_model
    from clipft.sim.metaworld_scene import Variation
    from clipft.tasks import resolve_tasks

    task = resolve_tasks(task_name)[0]
    variations = [Variation.for_episode(0, trial) for trial in range(trials)]
    rng = np.random.default_rng(0)
    torch.manual_seed(0)
    model_config = ModelConfig(architecture=architecture, image_crop=list(image_crop))
    scorer = ClipScorer(model_config, task.t1, task.t2, loaded=load_model(model_config))
    load_before = os.getloadavg()

    world = SimWorld(task, trials, image_size=image_size, render=True, steps=repeats * steps + 10, substeps=substeps)
    observation = world.reset(variations)
    start = time.perf_counter()
    for _ in range(steps):
        world.act(rng.uniform(-0.2, 0.2, (trials, 3)))
        world.observe()
    render_physics = trials * steps / (time.perf_counter() - start)
    batch = scorer.model_inputs(observation.images)
    with torch.no_grad():
        scorer.model.encode_image(batch)  # warm-up
        start = time.perf_counter()
        for _ in range(steps):
            scorer.model.encode_image(batch)
    encoder_only = trials * steps / (time.perf_counter() - start)

    view = model_view(scorer, image_size)
    worlds = {"reference": world}
    if view is not None:
        worlds["fast"] = SimWorld(
            task,
            trials,
            image_size=image_size,
            steps=steps + 10,
            substeps=substeps,
            view=view,
            mesh_cell=FAST_MESH_CELL,
        )
        _timed_trials(worlds["fast"], scorer, variations, 2, task, rng)  # warm-up: renderers, shader variants
    wall: dict[str, list[float]] = {name: [] for name in worlds}
    cpu: dict[str, list[float]] = {name: [] for name in worlds}
    for repeat in range(repeats):
        for name in list(worlds)[:: 1 if repeat % 2 == 0 else -1]:
            seconds, cpu_seconds = _timed_trials(worlds[name], scorer, variations, steps, task, rng)
            wall[name].append(trials * steps / seconds)
            cpu[name].append(trials * steps / cpu_seconds)
    for open_world in worlds.values():
        open_world.close()
    fast = "fast" if view is not None else "reference"
    speedups = [f / r for f, r in zip(wall[fast], wall["reference"], strict=True)]
    cpu_speedups = [f / r for f, r in zip(cpu[fast], cpu["reference"], strict=True)]

    goal_world = SimWorld(task, trials, render=False, steps=10 * steps + 10, substeps=substeps)
    start = time.perf_counter()
    run_trials(goal_world, GoalScorer(), variations, 10 * steps, task.success_distance, ControllerConfig(), rng)
    goal = trials * 10 * steps / (time.perf_counter() - start)
    goal_world.close()
    return {
        "architecture": architecture,
        "trials_in_lockstep": trials,
        "substeps": substeps,
        "camera_size": image_size,
        "fast_path_view": None if view is None else {"crop": list(view.crop), "size": view.size},
        "fast_path_mesh_cell_m": FAST_MESH_CELL if view is not None else 0.0,
        "repeats": repeats,
        "render_physics_steps_per_s": render_physics,
        "encoder_only_images_per_s": encoder_only,
        "control_steps_per_s": float(np.median(wall["reference"])),
        "reference_steps_per_s": float(np.median(wall["reference"])),
        "closed_loop_steps_per_s": float(np.median(wall[fast])),
        "speedup_vs_reference": float(np.median(speedups)),
        "reference_steps_per_cpu_s": float(np.median(cpu["reference"])),
        "closed_loop_steps_per_cpu_s": float(np.median(cpu[fast])),
        "cpu_speedup_vs_reference": float(np.median(cpu_speedups)),
        "repeat_speedups": speedups,
        "goal_oracle_steps_per_s": goal,
        "load_average_before": list(load_before),
        "load_average_after": list(os.getloadavg()),
    }


def protocol_control_steps(trials: int = 100) -> int:
    """Control steps of the paper's protocol for one scorer: 6 tasks x trials x the task's episode length."""
    from clipft.tasks import resolve_tasks

    return trials * sum(task.episode_steps for task in resolve_tasks("all"))


@dataclass
class BenchEvalConfig:
    """Closed-loop control steps/s with a CLIP scorer (today's path and the fast path) beside render + physics and the encoder alone.

    Example: clipft bench eval --architectures clipft-tiny-p16-112 --repeats 3 --json eval.json
    """

    architectures: str = "clipft-tiny-p16-112,ViT-B-32"
    """Comma list of open_clip architectures."""
    task: str = "drawer-open"
    """MetaWorld task of the closed loop."""
    trials: int = 10
    """Trials in lockstep (eval's --lockstep)."""
    steps: int = 0
    """Timed control steps per measurement (0: 60 for tiny models, 10 otherwise)."""
    threads: int = 0
    """Torch threads (0: torch's default)."""
    substeps: int = 8
    """MetaWorld steps per control step (eval's default 8)."""
    repeats: int = 3
    """Closed-loop measurements per path, alternating (rates: medians)."""
    image_crop: list[int] = field(default_factory=list)
    """The models' crop of the camera image, [left, top, right, bottom] (``model.image_crop``; [] all of it)."""
    json: Path | None = None
    """Also write the figures to this JSON file."""


def bench_eval(cfg: BenchEvalConfig) -> int:
    """Run the benchmark, print its table (and write --json); 0 when done."""
    import torch

    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    total = protocol_control_steps()
    print(
        f"clipft bench eval: {cfg.task}, {cfg.trials} trials in lockstep, 224x224 camera, {cfg.substeps} substeps, "
        f"{torch.get_num_threads()} torch threads, {os.cpu_count()} CPUs"
    )
    results = []
    for architecture in cfg.architectures.split(","):
        steps = cfg.steps or (60 if architecture.startswith("clipft-tiny") else 10)
        result = measure_eval(
            architecture,
            cfg.task,
            cfg.trials,
            steps,
            substeps=cfg.substeps,
            repeats=cfg.repeats,
            image_crop=tuple(cfg.image_crop),
        )
        result["over_render_physics"] = result["control_steps_per_s"] / result["render_physics_steps_per_s"]
        result["over_encoder_only"] = result["control_steps_per_s"] / result["encoder_only_images_per_s"]
        result["protocol_hours_one_process"] = total / result["control_steps_per_s"] / 3600
        result["fast_protocol_hours_one_process"] = total / result["closed_loop_steps_per_s"] / 3600
        results.append(result)
        print(
            f"  {architecture:22s} render+physics {result['render_physics_steps_per_s']:7.1f} steps/s   "
            f"encoder only {result['encoder_only_images_per_s']:7.1f} images/s   "
            f"closed loop {result['control_steps_per_s']:7.1f} steps/s (224-px reference path)"
        )
        print(
            f"  {'':22s} ratio to render+physics {result['over_render_physics']:.2f} (tiny target >= 0.7), "
            f"to encoder only {result['over_encoder_only']:.2f} (ViT-B-32 target >= 0.8)"
        )
        if result["fast_path_view"] is not None:
            print(
                f"  {'':22s} fast path (model view {result['fast_path_view']}) {result['closed_loop_steps_per_s']:7.1f} "
                f"steps/s: {result['speedup_vs_reference']:.2f} x the reference (target >= 2.5), "
                f"{result['cpu_speedup_vs_reference']:.2f} x per CPU second"
            )
        print(
            f"  {'':22s} paper protocol (6 tasks x 100 trials = {total:,} control steps) at this rate: "
            f"{result['protocol_hours_one_process']:.2f} h ({result['fast_protocol_hours_one_process']:.2f} h fast path)"
        )
    goal_rate = results[0]["goal_oracle_steps_per_s"]
    print(f"  Goal oracle (no rendering) {goal_rate:7.1f} steps/s: paper protocol {total / goal_rate / 60:.1f} min")
    load = results[-1]["load_average_after"]
    print(f"  load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} (over {os.cpu_count()} CPUs)")
    if cfg.json:
        tiny = next((result for result in results if result["fast_path_view"] is not None), results[0])
        figures = {
            key: tiny[key]
            for key in ("architecture", "closed_loop_steps_per_s", "reference_steps_per_s", "speedup_vs_reference")
        }
        write_figures({**figures, "architectures": results}, cfg.json)
    return 0
