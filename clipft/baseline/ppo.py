"""The paper's PPO baseline (section 4.2, Table 2) with stable-baselines3: ``train_ppo(cfg)``.

One policy learns the six MetaWorld tasks from the paper's input (``clipft.baseline.env``: the
environments, input, action and reward) with Table 2's actor-critic (``clipft.baseline.policy``);
``clipft.baseline.rollout`` runs a trained policy's evaluation trials. A control step holds the
action for ``substeps`` MetaWorld steps (8: the paper's 0.1 s control step).

A run folder (``clipft.train.run_folder``) holds ``config.yaml``, ``metrics.jsonl``/``metrics.csv``
(one row per PPO update), ``checkpoints/episode-N`` (stable-baselines3 model zip with the
optimizer, and ``state.json`` with the step, episode and per-environment counters; the last
``keep_checkpoints`` kept) and, at the end, ``policy.zip``: the policy in stable-baselines3's own
format (``clipft.baseline.policy.PaperPPO.load(path)``, or plain ``stable_baselines3.PPO.load``
with clipft installed), which ``clipft eval`` takes as a column (``kind: ppo``).
"""

from __future__ import annotations

import json
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger

from clipft.baseline.config import PPOConfig
from clipft.baseline.env import REWARD_NORMALIZER, make_envs, training_envs
from clipft.baseline.policy import (  # noqa: F401 - PaperActorCriticPolicy: policies saved before the split name it here
    PaperActorCriticPolicy,
    PaperPPO,
    build_model,
)
from clipft.interrupt import StopRequest
from clipft.tasks import resolve_tasks
from clipft.train.run_folder import (
    METRICS,
    append_metrics,
    check_run_folder,
    checkpoints,
    metrics_to_csv,
    save_config,
    trim_metrics,
    write_checkpoint,
)

POLICY = "policy.zip"
STATE = "state.json"
MODEL = "model.zip"


class _UpdateHook(BaseCallback):
    """Stops a rollout at a stop request, and times the rollout."""

    def __init__(self, stop):
        super().__init__()
        self.stop = stop
        self.stopped = False
        self.rollout_end = None

    def _on_step(self) -> bool:
        if self.stop:
            self.stopped = True
            return False
        return True

    def _on_rollout_end(self) -> None:
        self.rollout_end = time.perf_counter()


@dataclass
class PPOResult:
    run: Path
    episodes: int
    timesteps: int
    complete: bool
    policy: Path | None
    success: float
    """clipft-rule success (any step) over the last 100 training episodes."""


_RESUMABLE_CHANGES = ("resume", "episodes", "checkpoint_every", "keep_checkpoints", "threads")
"""Settings a resumed run may change (its length and housekeeping, not what it learns)."""


def latest_checkpoint(run: Path) -> Path | None:
    complete = [path for path in checkpoints(run, "episode", STATE) if (path / MODEL).is_file()]
    return complete[-1] if complete else None


def prepare_run(cfg: PPOConfig) -> Path | None:
    """Check the run folder; return the checkpoint to resume from (or None). Never overwrites.

    On resume, the metrics rows of updates after that checkpoint (logged by a run killed later)
    are dropped: the resumed run logs those updates again, and each appears once.
    """
    check_run_folder(cfg, PPOConfig, "clipft baseline ppo", _RESUMABLE_CHANGES)
    if not cfg.resume:
        return None
    run = Path(cfg.output)
    checkpoint = latest_checkpoint(run)
    updates = json.loads((checkpoint / STATE).read_text())["updates"] if checkpoint is not None else 0
    trim_metrics(run, updates, key="update")
    return checkpoint


def save_checkpoint(model: PaperPPO, run: Path, state: dict, keep: int) -> Path:
    """checkpoints/episode-N (``run_folder.write_checkpoint``): the model zip and the reward
    normaliser, then state.json (written last: marks it complete)."""

    def write(folder: Path) -> None:
        timesteps = model.num_timesteps
        model.num_timesteps = state["timesteps"]
        model.save(folder / MODEL)
        model.num_timesteps = timesteps
        normalizer = model.get_vec_normalize_env()
        if normalizer is not None:
            normalizer.save(str(folder / REWARD_NORMALIZER))

    return write_checkpoint(run, "episode", state["episodes"], write, STATE, json.dumps(state) + "\n", keep)


def _reward_stats(finished: list[dict]) -> dict:
    """Means over an update's episodes of the learner's reward a step (before normalisation) and
    its spread, and of the model's term (``clipft.baseline.rewards.RewardStats``)."""
    keys = ("reward_mean", "reward_std", "model_reward_mean", "model_reward_std")
    return {
        key: float(np.mean([episode[key] for episode in finished])) for key in keys if finished and key in finished[0]
    }


def _torch_seed(seed: int, episodes: int) -> int:
    return (seed * 1_000_003 + episodes) % (2**31)


def train_ppo(cfg: PPOConfig, progress_factory=None) -> PPOResult:
    """Train (or, with ``cfg.resume``, continue) the PPO baseline; see the module docstring."""
    cfg.validate()
    run = Path(cfg.output)
    checkpoint = prepare_run(cfg)
    torch.set_num_threads(cfg.threads)
    tasks = resolve_tasks(cfg.tasks)
    if checkpoint is not None:
        state = json.loads((checkpoint / STATE).read_text())
    else:
        state = {"episodes": 0, "timesteps": 0, "updates": 0, "env_episodes": [0] * cfg.envs}
    env = make_envs(cfg, tasks, state["env_episodes"], checkpoint)
    environments = training_envs(env)
    if checkpoint is not None:
        model = PaperPPO.load(checkpoint / MODEL, env=env, device="cpu")
        model.num_timesteps = state["timesteps"]
        model._last_obs = None  # start the new environments with a reset
    else:
        model = build_model(cfg, env, tasks)
        save_config(cfg, run / "config.yaml", "clipft baseline ppo")
    model.set_logger(Logger(folder=None, output_formats=[]))
    model.set_random_seed(_torch_seed(cfg.seed, state["episodes"]))  # fresh action noise after a resume

    from tqdm import tqdm

    progress = (progress_factory or tqdm)(
        total=cfg.episodes, initial=min(state["episodes"], cfg.episodes), unit="episode", desc="ppo"
    )
    recent: deque = deque(maxlen=100)
    per_task: dict[str, deque] = {task.name: deque(maxlen=20) for task in tasks}
    checkpointed = state["episodes"]
    stop = StopRequest()
    with stop:
        while state["episodes"] < cfg.episodes and not stop:
            hook = _UpdateHook(stop)
            start = time.perf_counter()
            model.learn(cfg.update_steps, callback=hook, reset_num_timesteps=False, log_interval=None)
            if hook.stopped:  # stopped mid-rollout: no update happened; the checkpoint keeps the last one
                break
            end = time.perf_counter()
            finished = [episode for environment in environments for episode in environment.finished]
            for environment in environments:
                environment.finished.clear()
            state = {
                "episodes": state["episodes"] + len(finished),
                "timesteps": model.num_timesteps,
                "updates": state["updates"] + 1,
                "env_episodes": [environment.completed for environment in environments],
            }
            for episode in finished:
                recent.append(episode["success"])
                per_task[episode["task"]].append(episode["success"])
            row = {
                "update": state["updates"],
                "episodes": state["episodes"],
                "timesteps": state["timesteps"],
                "return": float(np.mean([episode["return"] for episode in finished])) if finished else None,
                "success": float(np.mean([episode["success"] for episode in finished])) if finished else None,
                "metaworld_success": float(np.mean([episode["metaworld_success"] for episode in finished]))
                if finished
                else None,
                "success_last_100": float(np.mean(recent)) if recent else None,
                **_reward_stats(finished),
                "steps_per_s": cfg.update_steps / (end - start),
                "rollout_steps_per_s": cfg.update_steps / (hook.rollout_end - start),
                "update_s": end - hook.rollout_end,
                **{f"success/{name}": float(np.mean(values)) for name, values in per_task.items() if values},
                **{key: float(value) for key, value in model.logger.name_to_value.items() if key.startswith("train/")},
            }
            append_metrics(run, row)
            progress.update(len(finished))
            progress.set_postfix(
                success=f"{row['success_last_100']:.2f}" if recent else "-", steps_per_s=f"{row['steps_per_s']:.0f}"
            )
            if state["episodes"] - checkpointed >= cfg.checkpoint_every or state["episodes"] >= cfg.episodes:
                save_checkpoint(model, run, state, cfg.keep_checkpoints)
                checkpointed = state["episodes"]
        if state["episodes"] > checkpointed or (stop and latest_checkpoint(run) is None):
            save_checkpoint(model, run, state, cfg.keep_checkpoints)
    progress.close()
    env.close()
    if (run / METRICS).is_file():
        metrics_to_csv(run, leading=("update", "episodes"))
    complete = state["episodes"] >= cfg.episodes
    policy = None
    if complete:
        policy = run / POLICY
        model.save(policy)
    return PPOResult(
        run=run,
        episodes=state["episodes"],
        timesteps=state["timesteps"],
        complete=complete,
        policy=policy,
        success=float(np.mean(recent)) if recent else float("nan"),
    )
