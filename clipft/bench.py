"""``clipft bench collect``: collection speed beside its render-only and physics-only bounds.

Everything is measured in the same run on the same machine, so the ratios are meaningful even
on a shared, noisy machine; the absolute figures are not comparable across runs.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class RateProbe:
    """A tqdm stand-in that records when samples were saved (for the steady-state rate)."""

    total: int = 0
    times: list[float] = field(default_factory=list)
    counts: list[int] = field(default_factory=list)

    def __call__(self, **kwargs) -> RateProbe:
        self.total = kwargs.get("total", 0)
        return self

    def update(self, count: int) -> None:
        self.times.append(time.perf_counter())
        self.counts.append(count)

    def set_postfix_str(self, text: str) -> None:
        pass

    def close(self) -> None:
        pass

    def steady_rate(self) -> float:
        """Samples/s from the first saved rollout to the last (excludes process start-up)."""
        if len(self.times) < 2:
            return float("nan")
        return sum(self.counts[1:]) / (self.times[-1] - self.times[0])


def measure_render_and_physics(task_name: str, image_size: int, frames: int = 300, steps: int = 3000) -> dict:
    """Render-only frames/s and physics-only env.step/s of one scene, in this process."""
    from clipft.sim.metaworld_scene import MetaWorldScene, Variation
    from clipft.tasks import resolve_tasks

    task = resolve_tasks(task_name)[0]
    scene = MetaWorldScene(task, image_size=image_size, max_steps=steps + 10)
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
        scene.env.step(action)
    physics_rate = steps / (time.perf_counter() - start)
    scene.close()
    return {"render_only_frames_per_s": render_rate, "physics_only_steps_per_s": physics_rate}


def measure_collect(
    task_name: str, image_size: int, samples: int, workers: int, folder: Path, episode_steps: int = 400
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


def _in_one_core(function, *args) -> dict:
    """Run ``function(*args)`` in a child process pinned to one CPU and return its result."""
    import multiprocessing

    context = multiprocessing.get_context("spawn")
    with context.Pool(1, initializer=os.sched_setaffinity, initargs=(0, {0})) as pool:
        return pool.apply(function, args)


def bench_collect_main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="clipft bench collect", description=__doc__)
    parser.add_argument("--task", default="drawer-open", help="task to collect (default drawer-open)")
    parser.add_argument("--samples", type=int, default=1500, help="samples per end-to-end measurement")
    parser.add_argument("--image-size", type=int, default=224)
    parser.add_argument("--json", type=Path, default=None, help="also write the figures to this JSON file")
    args = parser.parse_args(argv)

    figures: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="clipft-bench-") as folder:
        figures["one_core"] = {
            **_in_one_core(measure_render_and_physics, args.task, args.image_size),
            **_in_one_core(measure_collect, args.task, args.image_size, args.samples, 1, Path(folder)),
            "long_rollouts": _in_one_core(
                measure_collect, args.task, args.image_size, args.samples, 1, Path(folder), 1000
            ),
        }
        figures["machine"] = {
            **measure_render_and_physics(args.task, args.image_size),
            "workers_1": measure_collect(args.task, args.image_size, args.samples, 1, Path(folder)),
            "workers_2": measure_collect(args.task, args.image_size, args.samples, 2, Path(folder)),
        }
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
        "task": args.task,
        "samples": args.samples,
        "image_size": args.image_size,
        "cpus": os.cpu_count(),
    }

    print(
        f"clipft bench collect: task {args.task}, {args.image_size}x{args.image_size}, {args.samples} samples per run, {os.cpu_count()} CPUs"
    )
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
    print("ratios (targets: end to end >= 0.6 x render only; --workers 2 >= 1.6 x one worker):")
    for name, value in ratios.items():
        print(f"  {name:42s} {value:5.2f}")
    if args.json:
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
    return 0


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


def bench_train_main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="clipft bench train", description=measure_train.__doc__)
    parser.add_argument(
        "--architectures", default="clipft-tiny-p16-112,ViT-B-32", help="comma list of open_clip architectures"
    )
    parser.add_argument("--pairs", type=int, default=32, help="pairs per step")
    parser.add_argument(
        "--steps", type=int, default=0, help="timed steps per measurement (0: 20 for tiny models, 3 otherwise)"
    )
    parser.add_argument(
        "--group-sizes",
        default="0,8",
        help="comma list of data.group_size values to measure (0: independent pairs, the paper's sampling)",
    )
    parser.add_argument("--json", type=Path, default=None, help="also write the figures to this JSON file")
    args = parser.parse_args(argv)
    import torch

    print(
        f"clipft bench train: {args.pairs} pairs per step, {torch.get_num_threads()} torch threads, {os.cpu_count()} CPUs"
    )
    results = []
    group_sizes = [int(value) for value in args.group_sizes.split(",")]
    for architecture in args.architectures.split(","):
        steps = args.steps or (20 if architecture.startswith("clipft-tiny") else 3)
        for group_size in group_sizes:
            if group_size and (2 * args.pairs) % group_size:
                raise SystemExit(f"--group-sizes: {group_size} does not divide the {2 * args.pairs} frames of a step")
            result = measure_train(architecture, args.pairs, steps, group_size=group_size)
            result["ratio"] = result["pairs_per_s"] / result["model_only_pairs_per_s"]
            results.append(result)
            sampling = f"groups of {group_size}" if group_size else "pairs"
            print(
                f"  {architecture:22s} {sampling:12s} {result['pairs_per_step']:4d} pairs/step   "
                f"model only {result['model_only_pairs_per_s']:7.1f} pairs/s   "
                f"full step {result['pairs_per_s']:7.1f} pairs/s ({result['steps_per_s']:.2f} steps/s)   "
                f"ratio {result['ratio']:.2f} (target >= 0.9)"
            )
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")
    return 0


def measure_eval(
    architecture: str, task_name: str, trials: int, steps: int, image_size: int = 224, substeps: int = 8
) -> dict:
    """Closed-loop control steps/s with a CLIP scorer beside its two bounds, in one process.

    Render + physics only: the same K lockstep scenes stepped with random commands and rendered
    every step, no scoring. Encoder only: the model's batched image forward on a fixed,
    preprocessed batch of K images (one image per trial per control step). Full: ``run_trials``
    with the CLIP scorer (render, preprocess, one batched forward, controller, physics).
    The Goal oracle's rate (no rendering) is measured too.
    """
    import torch

    from clipft.control.clip_scorer import ClipScorer
    from clipft.control.closed_loop import GoalScorer, run_trials
    from clipft.control.controller import ControllerConfig
    from clipft.control.sim_world import SimWorld
    from clipft.models import ModelConfig, load_model
    from clipft.preprocess import normalise_images, preprocess_images
    from clipft.sim.metaworld_scene import Variation
    from clipft.tasks import resolve_tasks

    task = resolve_tasks(task_name)[0]
    variations = [Variation.for_episode(0, trial) for trial in range(trials)]
    rng = np.random.default_rng(0)
    torch.manual_seed(0)
    model_config = ModelConfig(architecture=architecture)
    scorer = ClipScorer(model_config, task.t1, task.t2, loaded=load_model(model_config))

    world = SimWorld(task, trials, image_size=image_size, render=True, steps=steps + 10, substeps=substeps)
    observation = world.reset(variations)
    start = time.perf_counter()
    for _ in range(steps):
        world.act(rng.uniform(-0.2, 0.2, (trials, 3)))
        world.observe()
    render_physics = trials * steps / (time.perf_counter() - start)
    batch = normalise_images(
        preprocess_images(observation.images, scorer.image_size, scorer.crop), scorer.mean, scorer.std
    )
    with torch.no_grad():
        scorer.model.encode_image(batch)  # warm-up
        start = time.perf_counter()
        for _ in range(steps):
            scorer.model.encode_image(batch)
    encoder_only = trials * steps / (time.perf_counter() - start)
    start = time.perf_counter()
    run_trials(world, scorer, variations, steps, task.success_distance, ControllerConfig(), rng)
    full = trials * steps / (time.perf_counter() - start)
    world.close()

    goal_world = SimWorld(task, trials, render=False, steps=10 * steps + 10, substeps=substeps)
    start = time.perf_counter()
    run_trials(goal_world, GoalScorer(), variations, 10 * steps, task.success_distance, ControllerConfig(), rng)
    goal = trials * 10 * steps / (time.perf_counter() - start)
    goal_world.close()
    return {
        "architecture": architecture,
        "trials_in_lockstep": trials,
        "substeps": substeps,
        "render_physics_steps_per_s": render_physics,
        "encoder_only_images_per_s": encoder_only,
        "control_steps_per_s": full,
        "goal_oracle_steps_per_s": goal,
    }


def protocol_control_steps(trials: int = 100) -> int:
    """Control steps of the paper's protocol for one scorer: 6 tasks x trials x the task's episode length."""
    from clipft.tasks import resolve_tasks

    return trials * sum(task.episode_steps for task in resolve_tasks("all"))


def bench_eval_main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="clipft bench eval", description=measure_eval.__doc__)
    parser.add_argument(
        "--architectures", default="clipft-tiny-p16-112,ViT-B-32", help="comma list of open_clip architectures"
    )
    parser.add_argument("--task", default="drawer-open")
    parser.add_argument("--trials", type=int, default=10, help="trials in lockstep (eval's --lockstep)")
    parser.add_argument(
        "--steps", type=int, default=0, help="timed control steps per measurement (0: 60 for tiny models, 10 otherwise)"
    )
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    parser.add_argument("--substeps", type=int, default=8, help="MetaWorld steps per control step (eval's default 8)")
    parser.add_argument("--json", type=Path, default=None, help="also write the figures to this JSON file")
    args = parser.parse_args(argv)
    import torch

    if args.threads:
        torch.set_num_threads(args.threads)
    total = protocol_control_steps()
    print(
        f"clipft bench eval: {args.task}, {args.trials} trials in lockstep, 224x224 camera, {args.substeps} substeps, "
        f"{torch.get_num_threads()} torch threads, {os.cpu_count()} CPUs"
    )
    results = []
    for architecture in args.architectures.split(","):
        steps = args.steps or (60 if architecture.startswith("clipft-tiny") else 10)
        result = measure_eval(architecture, args.task, args.trials, steps, substeps=args.substeps)
        result["over_render_physics"] = result["control_steps_per_s"] / result["render_physics_steps_per_s"]
        result["over_encoder_only"] = result["control_steps_per_s"] / result["encoder_only_images_per_s"]
        result["protocol_hours_one_process"] = total / result["control_steps_per_s"] / 3600
        results.append(result)
        print(
            f"  {architecture:22s} render+physics {result['render_physics_steps_per_s']:7.1f} steps/s   "
            f"encoder only {result['encoder_only_images_per_s']:7.1f} images/s   "
            f"closed loop {result['control_steps_per_s']:7.1f} steps/s"
        )
        print(
            f"  {'':22s} ratio to render+physics {result['over_render_physics']:.2f} (tiny target >= 0.7), "
            f"to encoder only {result['over_encoder_only']:.2f} (ViT-B-32 target >= 0.8)"
        )
        print(
            f"  {'':22s} paper protocol (6 tasks x 100 trials = {total:,} control steps) at this rate: "
            f"{result['protocol_hours_one_process']:.2f} h"
        )
    goal_rate = results[0]["goal_oracle_steps_per_s"]
    print(f"  Goal oracle (no rendering) {goal_rate:7.1f} steps/s: paper protocol {total / goal_rate / 60:.1f} min")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")
    return 0


def measure_ppo(
    envs: int = 4,
    updates: int = 3,
    epochs: int = 80,
    tasks: str = "all",
    update_steps: int = 2000,
    substeps: int = 8,
) -> dict:
    """PPO training steps/s (rollout and update) beside the environments' physics-only rate.

    The paper's configuration (PPOConfig defaults: 2,000 control steps per update, 80 epochs,
    500-step episodes, 8 MetaWorld steps per control step) with ``envs`` in-process environments;
    ``updates`` timed PPO updates after one untimed. Rates are control steps/s (policy decisions);
    MetaWorld steps/s are ``substeps`` times that.
    """
    import torch

    from clipft.baseline.config import PPOConfig
    from clipft.baseline.env import make_envs
    from clipft.baseline.policy import build_model
    from clipft.baseline.ppo import _UpdateHook
    from clipft.tasks import resolve_tasks

    cfg = PPOConfig(tasks=tasks, envs=envs, epochs=epochs, update_steps=update_steps // envs * envs, substeps=substeps)
    cfg.validate()
    torch.set_num_threads(cfg.threads)
    task_specs = resolve_tasks(cfg.tasks)
    start = time.perf_counter()
    env = make_envs(cfg, task_specs, [0] * envs)
    startup = time.perf_counter() - start
    env.reset()
    rng = np.random.default_rng(0)
    steps = cfg.update_steps // envs
    start = time.perf_counter()
    for _ in range(steps):
        env.step(rng.uniform(-1, 1, (envs, 3)).astype(np.float32))
    physics = steps * envs / (time.perf_counter() - start)
    model = build_model(cfg, env, task_specs)
    model.learn(cfg.update_steps, reset_num_timesteps=False, log_interval=None)  # warm-up
    rollout_time = update_time = 0.0
    for _ in range(updates):
        hook = _UpdateHook(stop=None)
        start = time.perf_counter()
        model.learn(cfg.update_steps, callback=hook, reset_num_timesteps=False, log_interval=None)
        end = time.perf_counter()
        rollout_time += hook.rollout_end - start
        update_time += end - hook.rollout_end
    env.close()
    total_steps = updates * cfg.update_steps
    rate = total_steps / (rollout_time + update_time)
    full_steps = cfg.episodes * cfg.episode_steps
    return {
        "envs": envs,
        "epochs": epochs,
        "substeps": substeps,
        "update_steps": cfg.update_steps,
        "startup_s": startup,
        "physics_only_steps_per_s": physics,
        "rollout_steps_per_s": total_steps / rollout_time,
        "update_s": update_time / updates,
        "training_steps_per_s": rate,
        "training_metaworld_steps_per_s": rate * substeps,
        "full_run_steps": full_steps,
        "full_run_minutes": (full_steps / rate + startup) / 60,
    }


def bench_ppo_main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="clipft bench ppo", description=measure_ppo.__doc__)
    parser.add_argument("--envs", default="4", help="comma list of in-process environment counts, e.g. 1,4")
    parser.add_argument("--updates", type=int, default=3, help="timed PPO updates (2,000 steps each)")
    parser.add_argument("--epochs", type=int, default=80, help="optimisation epochs per update (paper: 80)")
    parser.add_argument("--substeps", type=int, default=8, help="MetaWorld steps per control step (paper: 0.1 s = 8)")
    parser.add_argument("--tasks", default="all")
    parser.add_argument("--json", type=Path, default=None, help="also write the figures to this JSON file")
    args = parser.parse_args(argv)
    print(
        f"clipft bench ppo: {args.tasks}, {args.epochs} epochs per 2,000-step update, {args.substeps} MetaWorld "
        f"steps per control step, 1 torch thread, {os.cpu_count()} CPUs (rates in control steps/s)"
    )
    results = []
    for envs in (int(value) for value in args.envs.split(",")):
        result = measure_ppo(envs, args.updates, args.epochs, args.tasks, substeps=args.substeps)
        results.append(result)
        print(
            f"  {envs} envs: physics only {result['physics_only_steps_per_s']:7.1f} steps/s   "
            f"rollout {result['rollout_steps_per_s']:7.1f} steps/s   update {result['update_s']:.2f} s   "
            f"training {result['training_steps_per_s']:7.1f} steps/s "
            f"({result['training_metaworld_steps_per_s']:.0f} MetaWorld steps/s)"
        )
        print(
            f"  {'':7s} start-up {result['startup_s']:.1f} s; the paper's 3,000 episodes "
            f"({result['full_run_steps']:,} control steps) at this rate: {result['full_run_minutes']:.1f} min"
        )
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")
    return 0


def synthetic_episode(frames: int, size: int = 224, seed: int = 0) -> np.ndarray:
    """(frames, size, size, 3) uint8 camera-like frames: a bright square sliding over a smooth background."""
    rng = np.random.default_rng(seed)
    ramp = np.linspace(40, 200, size)
    background = np.empty((size, size, 3))
    background[..., 0], background[..., 1], background[..., 2] = ramp[None, :], ramp[:, None], 90
    episode = np.repeat(background.astype(np.uint8)[None], frames, axis=0)
    side = size // 6
    for index in range(frames):
        left = int((size - side) * index / max(frames - 1, 1))
        episode[index, size // 3 : size // 3 + side, left : left + side] = rng.integers(180, 255, 3)
    return episode


def measure_score(architecture: str, frames: int, batch_size: int = 64, image_size: int = 224) -> dict:
    """Scoring speed (frames/s) beside the encoder-only rate of the same model, in one process.

    Encoder only: the model's batched image forward on preprocessed, normalised inputs of
    ``batch_size`` frames. Scoring: ``ProgressModel.score_episode`` on camera frames in memory
    (crop and bicubic resize, normalisation, forward, R1 - R2 and progress). Command:
    ``clipft score`` of the same frames as a folder of PNGs (reading and decoding, scoring,
    writing scores.csv, summary.json and one plot).
    """
    import torch

    from clipft.models import ModelConfig
    from clipft.preprocess import normalise_images, preprocess_images
    from clipft.score import ProgressModel
    from clipft.score.command import score
    from clipft.score.config import ScoreConfig
    from clipft.tasks import TASKS

    task = TASKS["drawer-open"]
    torch.manual_seed(0)
    model_config = ModelConfig(architecture=architecture)
    model = ProgressModel(model_config, task.t1, task.t2, batch_size=batch_size)
    episode = synthetic_episode(frames, image_size)
    scorer = model.scorer
    batches = [
        normalise_images(
            preprocess_images(episode[start : start + batch_size], scorer.image_size, scorer.crop),
            scorer.mean,
            scorer.std,
        )
        for start in range(0, frames, batch_size)
    ]
    with torch.no_grad():
        scorer.model.encode_image(batches[0])  # warm-up
        start = time.perf_counter()
        for batch in batches:
            scorer.model.encode_image(batch)
    encoder_only = frames / (time.perf_counter() - start)
    start = time.perf_counter()
    model.score_episode(episode)
    scoring = frames / (time.perf_counter() - start)

    from PIL import Image

    folder = Path(tempfile.mkdtemp(prefix="clipft-bench-score-"))
    try:
        for index, frame in enumerate(episode):
            Image.fromarray(frame).save(folder / f"{index:05d}.png")
        cfg = ScoreConfig(
            source=str(folder),
            model=model_config,
            task=task.name,
            output=str(folder / "out"),
            batch_size=batch_size,
            plots=1,
            threads=torch.get_num_threads(),
        )
        start = time.perf_counter()
        score(cfg, progress_factory=RateProbe())
        command = frames / (time.perf_counter() - start)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return {
        "architecture": architecture,
        "frames": frames,
        "batch_size": batch_size,
        "camera_size": image_size,
        "encoder_only_images_per_s": encoder_only,
        "scoring_frames_per_s": scoring,
        "over_encoder_only": scoring / encoder_only,
        "command_frames_per_s": command,
    }


def bench_score_main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="clipft bench score", description=measure_score.__doc__)
    parser.add_argument("--architectures", default="clipft-tiny-p16-112,ViT-B-32", help="comma list of architectures")
    parser.add_argument("--frames", type=int, default=0, help="frames scored (0: 512 for tiny models, 64 otherwise)")
    parser.add_argument("--batch-size", type=int, default=64, help="frames per model forward")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--json", type=Path, default=None, help="also write the figures to this JSON file")
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(args.threads)
    print(
        f"clipft bench score: 224x224 camera frames, batches of {args.batch_size}, "
        f"{torch.get_num_threads()} torch threads, {os.cpu_count()} CPUs"
    )
    results = []
    for architecture in args.architectures.split(","):
        frames = args.frames or (512 if architecture.startswith("clipft-tiny") else 64)
        result = measure_score(architecture, frames, args.batch_size)
        results.append(result)
        print(
            f"  {architecture:22s} encoder only {result['encoder_only_images_per_s']:7.1f} images/s   "
            f"scoring {result['scoring_frames_per_s']:7.1f} frames/s ({result['over_encoder_only']:.2f} x, target >= 0.8)   "
            f"clipft score of PNG files {result['command_frames_per_s']:7.1f} frames/s"
        )
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")
    return 0
