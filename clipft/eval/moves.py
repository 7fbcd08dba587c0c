"""``collect_moves(cfg)``: the randomized controller's own moves, recorded as LeRobot datasets.

Closed-loop trials (each column a scorer, as in ``clipft eval``: the Goal oracle, no signal, or a
CLIP model) are recorded at every control step, without the collection's threshold: each trial is
one episode in the schema of ``clipft collect``, so two consecutive frames are one move of the
controller, labelled by the true change of distance. Moves that leave the object still (the arm
moving alone) stay in: the thresholded training data never hold them, yet most of a trial's moves
are such moves. ``clipft.train.moves`` reads the datasets back to train on and to score a signal
the way the controller uses it. Trial k of a column has the variation and random moves of trial k
of the same column in ``clipft eval`` at the same seed.
"""

from __future__ import annotations

import dataclasses
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from clipft.collect.config import Camera, check_writable
from clipft.control.controller import ControllerConfig
from clipft.errors import ConfigError
from clipft.scorers import ScorerConfig
from clipft.tasks import TaskSpec, resolve_tasks

MOVES_SOURCE = "controller"
"""``DatasetMeta.source`` of a move dataset: every control step of closed-loop trials."""


def _default_columns() -> list[ScorerConfig]:
    return [ScorerConfig(name="Goal", kind="goal"), ScorerConfig(name="No signal", kind="none")]


@dataclass
class MovesConfig:
    """Record closed-loop trials of the randomized controller, every control step, as datasets.

    Example: clipft collect-moves datasets/demo-moves.yaml
    """

    task: str = "drawer-open"
    """Task(s): a short name, a comma list, or 'all' (the paper's six)."""
    trials: int = 10
    """Trials per task and column; each trial is one episode of the dataset."""
    steps: int = 150
    """Control steps recorded per trial (0: the task's episode length)."""
    seed: int = 3000
    """Base MT1 seed of the trial variations (as ``clipft eval --seed``). Keep it apart from
    evaluation (0 up), collection (1000 up) and any held-out set."""
    scorers: list[ScorerConfig] = field(default_factory=_default_columns)
    """The controllers whose moves are recorded: columns as in ``clipft eval`` (goal, none, clip)."""
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    """Randomized-controller gains and switches (the paper's by default)."""
    lockstep: int = 5
    """Trials run in lockstep."""
    camera: Camera = "corner4"
    """Camera of the recorded images (use the evaluation's)."""
    image_size: int = 224
    """Recorded image side (use the evaluation's)."""
    substeps: int = 8
    """MetaWorld steps per control step (8: the paper's 0.1 s; see ``clipft eval``)."""
    output: str = "outputs/moves"
    """Folder receiving one dataset per task, at OUTPUT/<task>."""
    resume: bool = False
    """Complete existing move datasets in OUTPUT (without it an existing dataset is an error)."""
    threads: int = 1
    """torch intra-op threads of CLIP columns (0: torch's default)."""
    image_stats_frames: int = 10
    """Frames per episode for LeRobot's image statistics."""

    def validate(self) -> None:
        resolve_tasks(self.task)
        if self.trials < 1 or self.lockstep < 1 or self.steps < 0 or self.substeps < 1:
            raise ConfigError(
                f"trials, lockstep and substeps must be >= 1 and steps >= 0, got {self.trials}, "
                f"{self.lockstep}, {self.substeps}, {self.steps}"
            )
        if not self.scorers:
            raise ConfigError("scorers is empty: give at least one column (kind goal, none or clip)")
        names = [scorer.name for scorer in self.scorers]
        if len(set(names)) != len(names):
            raise ConfigError(f"scorer names must be unique, got {names}")
        for scorer in self.scorers:
            if scorer.kind == "ppo":
                raise ConfigError(f"scorer {scorer.name!r}: moves are the controller's; kind ppo has none")
            if scorer.tasks:
                raise ConfigError(
                    f"scorer {scorer.name!r}: tasks {scorer.tasks!r} is for clipft eval's columns; collect-moves "
                    "records every column on every task of --task (give one spec per task instead)"
                )
            if scorer.perturbation is not None:
                raise ConfigError(
                    f"scorer {scorer.name!r}: perturbation is for clipft eval's columns, not collect-moves"
                )
            scorer.validate()
        self.controller.validate()
        check_writable(Path(self.output))

    def episode(self, column: int, trial: int) -> int:
        """The episode number (``rollout_episode``) of trial ``trial`` of column ``column``."""
        return column * self.trials + trial

    def comparable(self) -> dict:
        """The settings a resumed dataset must share."""
        return {
            key: value
            for key, value in dataclasses.asdict(self).items()
            if key not in ("output", "resume", "threads", "lockstep", "image_stats_frames", "task")
        }


def collect_moves(cfg: MovesConfig, progress_factory=None) -> list[tuple[str, Path, int, bool]]:
    """Record every task's trials; returns (task, dataset root, episodes, complete) per task."""
    cfg.validate()
    import torch
    from tqdm import tqdm

    from clipft.collect.episodes import quiet_libraries
    from clipft.interrupt import StopRequest
    from clipft.scorers import load_scorer_models

    quiet_libraries()

    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    tasks = resolve_tasks(cfg.task)
    for task in tasks:
        _check_resumable(Path(cfg.output) / task.name, cfg)
    loaded = load_scorer_models(cfg.scorers)
    results = []
    with StopRequest() as stop:
        for task in tasks:
            root = Path(cfg.output) / task.name
            total = len(cfg.scorers) * cfg.trials
            progress = (progress_factory or tqdm)(total=total, desc=f"moves {task.name}", unit="trial")
            episodes = _record_task(task, root, cfg, loaded, stop, progress)
            progress.close()
            results.append((task.name, root, episodes, episodes == total))
            if stop:
                break
    return results


def _check_resumable(root: Path, cfg: MovesConfig) -> None:
    """Refuse an existing dataset without --resume or with other settings; repair what a kill left."""
    from clipft.collect.dataset import CLIPFT_META, DatasetMeta
    from clipft.collect.resume import repair_for_resume

    if not root.exists():
        return
    if not cfg.resume:
        raise ConfigError(
            f"{root} already holds a move dataset; pass --resume to complete it, or choose another --output"
        )
    if not (root / CLIPFT_META).is_file():
        repair_for_resume(root)  # killed while LeRobot created it: removed; anything else is refused
        return
    meta = DatasetMeta.read(root)
    saved = {key: value for key, value in meta.config.items() if key in cfg.comparable()}
    if meta.source != MOVES_SOURCE or saved != cfg.comparable():
        differing = sorted(key for key, value in cfg.comparable().items() if saved.get(key) != value)
        raise ConfigError(
            f"--resume: {root} was recorded with other settings ({', '.join(differing) or 'not a move dataset'}); "
            "use the same settings or another --output"
        )
    repair_for_resume(root)


def _record_task(task: TaskSpec, root: Path, cfg: MovesConfig, loaded: dict, stop, progress) -> int:
    """Append the task's missing trials to its dataset; returns the episodes it holds."""
    from clipft.collect.dataset import DatasetMeta, create_dataset, open_dataset
    from clipft.collect.episodes import EpisodeWriter
    from clipft.collect.resume import stored_rollouts
    from clipft.collect.writer import episode_saving

    _, stored = stored_rollouts(root)
    progress.update(len(stored))
    pending = [
        (column, trial)
        for column in range(len(cfg.scorers))
        for trial in range(cfg.trials)
        if cfg.episode(column, trial) not in stored
    ]
    if not pending:
        return len(stored)
    created = not root.exists()
    dataset = create_dataset(root, task, cfg.image_size) if created else open_dataset(root, task)
    meta = DatasetMeta.read(root) if not created else DatasetMeta.for_task(task, _collect_settings(cfg))
    meta.source = MOVES_SOURCE
    meta.samples_target = len(cfg.scorers) * cfg.trials * ((cfg.steps or task.episode_steps) + 1)
    meta.config = dataclasses.asdict(cfg)
    meta.write(root)
    with episode_saving(cfg.image_stats_frames):
        writer = EpisodeWriter(dataset, lambda frames: progress.update(1))
        try:
            for column, trials in _lockstep_batches(pending, cfg.lockstep):
                episodes = _record_batch(task, cfg, column, trials, loaded, stop)
                if episodes is None:
                    break
                for frames in episodes:
                    writer.submit(frames)
        finally:
            writer.finish()
            if created and not stored_rollouts(root)[1]:
                shutil.rmtree(root)  # stopped before the first trial ended: nothing to keep
    return len(stored_rollouts(root)[1])


def _collect_settings(cfg: MovesConfig):
    """The fields ``DatasetMeta.for_task`` reads from a collection config, for a move dataset (no threshold)."""
    from types import SimpleNamespace

    return SimpleNamespace(threshold=0.0, camera=cfg.camera, image_size=cfg.image_size, seed=cfg.seed, samples=0)


def _lockstep_batches(pending: list[tuple[int, int]], size: int):
    """(column, trials) batches of at most ``size`` trials of one column."""
    by_column: dict[int, list[int]] = {}
    for column, trial in pending:
        by_column.setdefault(column, []).append(trial)
    for column, trials in by_column.items():
        for start in range(0, len(trials), size):
            yield column, trials[start : start + size]


def _record_batch(task: TaskSpec, cfg: MovesConfig, column: int, trials: list[int], loaded: dict, stop):
    """Run one lockstep batch; the frames of each trial (one episode each), or None when stopped."""
    from clipft.collect.dataset import sample_frame
    from clipft.control.closed_loop import run_trials
    from clipft.control.sim_world import SimWorld
    from clipft.eval.protocol import trial_rngs, trial_variation
    from clipft.scorers import build_scorer, column_controller

    scorer_config = cfg.scorers[column]
    steps = cfg.steps or task.episode_steps
    frames: list[list[dict]] = [[] for _ in trials]
    y_before = np.zeros(len(trials))

    def record(step: int, observation, command) -> None:
        y = -np.linalg.norm(observation.target - observation.object, axis=1)
        commands = np.zeros((len(trials), 3)) if command is None else np.asarray(command)
        for row, trial in enumerate(trials):
            distance = float(observation.success_distance[row])
            frames[row].append(
                sample_frame(
                    image=observation.images[row],
                    state=np.append(observation.robot[row], 1.0),
                    action=np.append(commands[row], 1.0),
                    robot=observation.robot[row],
                    obj=observation.object[row],
                    target=observation.target[row],
                    y=float(y[row]),
                    y_previous=float(y[row] if step == 0 else y_before[row]),
                    distance=distance,
                    success=distance <= task.success_distance,
                    metaworld_success=bool(observation.metaworld_success[row]),
                    step=step,
                    episode=cfg.episode(column, trial),
                    task=task.t1,
                )
            )
        y_before[:] = y

    scorer = build_scorer(scorer_config, task, loaded)
    world = SimWorld(
        task, len(trials), camera=cfg.camera, image_size=cfg.image_size, render=True, steps=steps, substeps=cfg.substeps
    )
    try:
        records = run_trials(
            world,
            scorer,
            [trial_variation(cfg.seed, trial, task) for trial in trials],
            steps,
            task.success_distance,
            column_controller(cfg.controller, scorer_config, task),
            trial_rngs(cfg.seed, task, scorer_config.name, trials),
            stop,
            on_step=record,
        )
    finally:
        world.close()
    return None if records is None else frames
