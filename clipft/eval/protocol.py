"""Which trial is which: the task variation and the random generator of every evaluation trial.

A trial's variation and random moves depend only on the suite's seed, the task, the column and the
trial number (not on its batch, shard or worker), and a task with a protocol (P initial positions x
R trials) repeats it: trial k of a task with protocol sets of size S is trial k mod S of seed + k // S.
"""

from __future__ import annotations

import zlib

import numpy as np

from clipft.sim.metaworld_scene import Variation
from clipft.tasks import TaskSpec


def protocol_set_size(task: TaskSpec | None) -> int:
    """Trials in one protocol set of ``task`` (P positions x R trials each); 0 when it has no sets."""
    if task is None or not task.eval_positions or not task.eval_trials_per_position:
        return 0
    return task.eval_positions * task.eval_trials_per_position


def protocol_trial(seed: int, trial: int, task: TaskSpec | None = None) -> tuple[int, int]:
    """(seed, trial) of the run that a trial repeats: trial k of a task with protocol sets of size S is
    trial k mod S of seed + k // S, so ``--trials=150`` at seed 0 is exactly the five 30-trial runs at
    seeds 0 .. 4, the same initial positions and random moves."""
    size = protocol_set_size(task)
    if not size:
        return seed, trial
    return seed + trial // size, trial % size


def trial_variation(seed: int, trial: int, task: TaskSpec | None = None) -> Variation:
    """The task variation of a trial; a task with ``eval_positions`` P starts trial k from position k mod P
    of its protocol set (the paper's real-robot protocol: 5 initial positions x 6 trials)."""
    seed, trial = protocol_trial(seed, trial, task)
    if task is not None and task.eval_positions:
        return Variation.for_episode(seed, trial % task.eval_positions)
    return Variation.for_episode(seed, trial)


def trial_perturbation_seeds(seed: int, task: TaskSpec, trials) -> list[list[int]]:
    """The seed sequence of each trial's perturbation of the images (``clipft.sim.perturb``): from the suite's
    seed, the task and the trial (its protocol set's, as ``protocol_trial``), not the column, so every column
    of a trial sees the same scene whatever its batch, shard or worker."""
    key = zlib.crc32(f"perturbation/{task.name}".encode())
    return [
        [run_seed, key, run_trial] for run_seed, run_trial in (protocol_trial(seed, trial, task) for trial in trials)
    ]


def trial_rngs(seed: int, task: str | TaskSpec, scorer: str, trials) -> list[np.random.Generator]:
    """One generator per trial: a trial's random moves do not depend on its batch, shard or worker
    (nor on its protocol set's place in a longer run: ``protocol_trial``)."""
    spec = task if isinstance(task, TaskSpec) else None
    key = zlib.crc32(f"{spec.name if spec else task}/{scorer}".encode())
    generators = []
    for trial in trials:
        run_seed, run_trial = protocol_trial(seed, trial, spec)
        generators.append(np.random.default_rng([run_seed, key, run_trial]))
    return generators
