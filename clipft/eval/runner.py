"""Running an evaluation's trials: lockstep batches, in this process or dealt out to workers.

A batch is trials of one task and column that run together (one world, one batched forward per
step); each finished batch appends its records (``records.append_records``). With ``--workers``
the batches are dealt out to spawned processes (``clipft.workers``), each writing its own records
file, folded into episodes.jsonl when they end, however they end.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from clipft.control.closed_loop import run_trials
from clipft.eval.config import EvalConfig
from clipft.eval.plots import gif_path, save_gif
from clipft.eval.protocol import trial_perturbation_seeds, trial_rngs, trial_variation
from clipft.eval.records import WORKERS, absorb_worker_records, append_records, episode_record
from clipft.interrupt import StopRequest
from clipft.scorers import build_scorer, column_controller, load_column_policy, load_scorer_models
from clipft.tasks import TaskSpec, resolve_tasks
from clipft.workers import run_workers


@dataclass(frozen=True)
class TrialBatch:
    """Trials of one task and scorer that run in lockstep (one world, one batched forward per step)."""

    task: str
    scorer: str
    trials: tuple[int, ...]


def plan_batches(cfg: EvalConfig, tasks: list[TaskSpec], done: dict) -> list[TrialBatch]:
    """This shard's unfinished trials, in lockstep batches, task by task and scorer by scorer."""
    wanted = cfg.shard_trials()
    batches = []
    for task in tasks:
        for scorer in cfg.scorers:
            if not scorer.runs_on(task.name):
                continue
            finished = done.get((task.name, scorer.name), set())
            pending = [trial for trial in wanted if trial not in finished]
            for start in range(0, len(pending), cfg.lockstep):
                batches.append(TrialBatch(task.name, scorer.name, tuple(pending[start : start + cfg.lockstep])))
    return batches


def run_batches(cfg: EvalConfig, batches: list[TrialBatch], loaded: dict, episodes_path: Path, stop, on_done) -> None:
    """Run the batches, appending one record per finished trial to ``episodes_path``."""
    from clipft.control.sim_world import SimWorld, fast_render_options

    tasks = {task.name: task for task in resolve_tasks(cfg.tasks)}
    scorer_configs = {scorer.name: scorer for scorer in cfg.scorers}
    scorers: dict = {}
    for batch in batches:
        if stop:
            return
        task = tasks[batch.task]
        key = (batch.task, batch.scorer)
        steps = cfg.steps or task.episode_steps
        if scorer_configs[batch.scorer].kind == "ppo":  # a learned policy acts instead of the controller
            from clipft.baseline.rollout import run_policy_trials

            if batch.scorer not in scorers:
                scorers[batch.scorer] = load_column_policy(scorer_configs[batch.scorer])
            variations = [trial_variation(cfg.seed, trial, task) for trial in batch.trials]
            rngs = None
            if not scorer_configs[batch.scorer].deterministic:
                rngs = trial_rngs(cfg.seed, task, batch.scorer, batch.trials)
            records = run_policy_trials(scorers[batch.scorer], task, variations, steps, stop, cfg.substeps, rngs)
            perturbations = [None] * len(batch.trials)  # the policy acts on positions: no images to perturb
        else:
            if key not in scorers:
                scorers[key] = build_scorer(scorer_configs[batch.scorer], task, loaded)
            scorer = scorers[key]
            gif_row = batch.trials.index(0) if cfg.gif and 0 in batch.trials else None
            perturbation = cfg.column_perturbation(scorer_configs[batch.scorer])
            world = SimWorld(
                task,
                len(batch.trials),
                camera=cfg.camera,
                image_size=cfg.image_size,
                render=scorer.needs_images,
                steps=steps,
                substeps=cfg.substeps,
                perturbation=perturbation,
                perturbation_seeds=trial_perturbation_seeds(cfg.seed, task, batch.trials),
                # the fast path (clipft.control.sim_world), but not for image corruptions
                **fast_render_options(cfg.fast_render, scorer, cfg.image_size, perturbation),
            )
            try:
                records = run_trials(
                    world,
                    scorer,
                    [trial_variation(cfg.seed, trial, task) for trial in batch.trials],
                    steps,
                    task.success_distance,
                    column_controller(cfg.controller, scorer_configs[batch.scorer], task),
                    trial_rngs(cfg.seed, task, batch.scorer, batch.trials),
                    stop,
                    frames_of=gif_row,
                    frame_every=cfg.gif_every,
                    stop_at_success=cfg.stop_at_success,
                )
                perturbations = world.perturbations()
            finally:
                world.close()
        if records is None:  # stopped mid-batch: its trials are not kept
            return
        if records.frames:
            save_gif(gif_path(Path(cfg.output), batch.task, batch.scorer), records.frames)
        lines = "".join(
            json.dumps(episode_record(task, batch.scorer, trial, cfg.seed, steps, records, row, perturbations[row]))
            + "\n"
            for row, trial in enumerate(batch.trials)
        )
        append_records(episodes_path, lines)
        on_done(len(batch.trials))


def _worker(batches: list[TrialBatch], worker: int, stop: StopRequest, report, cfg: EvalConfig) -> None:
    """One evaluation process (``clipft.workers``): runs its batches into OUTPUT/.workers/worker-<w>.jsonl."""
    import torch

    torch.set_num_threads(1)  # the processes share the cores
    loaded = load_scorer_models(cfg.scorers, {batch.scorer for batch in batches})
    run_batches(cfg, batches, loaded, Path(cfg.output) / WORKERS / f"worker-{worker}.jsonl", stop, report)


def run_parallel(cfg: EvalConfig, batches: list[TrialBatch], episodes_path: Path, stop: StopRequest, progress) -> None:
    """Deal the batches out to ``cfg.workers`` processes; fold their records into ``episodes_path``."""
    (Path(cfg.output) / WORKERS).mkdir(exist_ok=True)
    run_workers(
        _worker,
        [batches[worker :: cfg.workers] for worker in range(cfg.workers)],
        stop,
        progress,
        args=(cfg,),
        finish=lambda: absorb_worker_records(Path(cfg.output), episodes_path),
        name="evaluation",
        kept=f"their finished trials were kept in {cfg.output}",
    )
