"""``clipft bench ppo``: PPO training steps/s beside the environments' physics-only rate."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clipft.bench.common import write_figures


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


@dataclass
class BenchPpoConfig:
    """PPO training steps/s (rollout and update) beside the environments' physics-only rate.

    Example: clipft bench ppo --envs 1,4 --updates 3
    """

    envs: str = "4"
    """Comma list of in-process environment counts, e.g. 1,4."""
    updates: int = 3
    """Timed PPO updates (2,000 steps each)."""
    epochs: int = 80
    """Optimisation epochs per update (paper: 80)."""
    substeps: int = 8
    """MetaWorld steps per control step (paper: 0.1 s = 8)."""
    tasks: str = "all"
    """Tasks to step (measure_ppo's tasks; all: every task)."""
    json: Path | None = None
    """Also write the figures to this JSON file."""


def bench_ppo(cfg: BenchPpoConfig) -> int:
    """Run the benchmark, print its table (and write --json); 0 when done."""
    print(
        f"clipft bench ppo: {cfg.tasks}, {cfg.epochs} epochs per 2,000-step update, {cfg.substeps} MetaWorld "
        f"steps per control step, 1 torch thread, {os.cpu_count()} CPUs (rates in control steps/s)"
    )
    results = []
    for envs in (int(value) for value in cfg.envs.split(",")):
        result = measure_ppo(envs, cfg.updates, cfg.epochs, cfg.tasks, substeps=cfg.substeps)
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
    write_figures(results, cfg.json)
    return 0
