"""Closed-loop trials: a scorer's signal drives the randomized controller in a world.

A scorer turns what the world shows into the controller's signal numerator: the Goal oracle
(the target is known: paper section 4.2) here; CLIP scorers (R1 - R2 of image-feature
differences) plug into the same ``reset``/``signal`` interface.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clipft.control.controller import ControllerConfig, RandomizedController, goal_signal


class NullScorer:
    """No signal (zero numerator): the approach term, stuck escape and random moves alone.

    The ablation column that shows how much of a success rate the scorer's signal earns.
    """

    name = "No signal"
    needs_images = False

    def reset(self, observation) -> None:
        pass

    def signal(self, observation) -> np.ndarray:
        return np.zeros(len(observation.robot))


class NoiseScorer:
    """Gaussian noise of a set size in place of a signal: one value per trial and step, the same on
    every axis (as a CLIP scorer's R1 - R2 is).

    The model-free control column: what a signal of size ``sigma`` and no direction earns the
    paper's controller, which divides the signal by a move of a few mm and adds the approach term.
    ``run_trials`` seeds it from the trials' generators (``seed``).
    """

    name = "Noise"
    needs_images = False

    def __init__(self, sigma: float):
        if not sigma > 0:
            raise ValueError(f"noise sigma must be > 0, got {sigma}")
        self.sigma = float(sigma)
        self._rngs: list[np.random.Generator] | None = None

    def seed(self, rng, trials: int) -> None:
        """Streams of its own, spawned from the controller's generator(s) (one Generator, or one per
        trial): the noise does not shift the random moves, and a trial's noise does not depend on
        its batch, shard or worker when each trial has its own generator."""
        self._rngs = list(rng.spawn(trials)) if isinstance(rng, np.random.Generator) else [g.spawn(1)[0] for g in rng]

    def reset(self, observation) -> None:
        if self._rngs is None or len(self._rngs) != len(observation.robot):
            raise ValueError(f"noise scorer: seed it with the generators of its {len(observation.robot)} trials")

    def signal(self, observation) -> np.ndarray:
        return self.sigma * np.array([rng.standard_normal() for rng in self._rngs])


class GoalScorer:
    """The paper's Goal oracle: -(|r_i - x_i,o[t]|^2 - |r_i - x_i,o[t-1]|^2) per axis.

    ``scalar=True``: the decrease of the whole squared distance, the same numerator for every
    axis (as a CLIP scorer's R1 - R2 is), for robots whose controller axes are not world axes
    (a wheeled base driven by linear and angular velocity).
    """

    name = "Goal"
    needs_images = False

    def __init__(self, scalar: bool = False):
        self.scalar = scalar

    def reset(self, observation) -> None:
        self._object_before = observation.object.copy()

    def signal(self, observation) -> np.ndarray:
        signal = goal_signal(observation.target, observation.object, self._object_before)
        self._object_before = observation.object.copy()
        return signal.sum(axis=1) if self.scalar else signal


@dataclass
class TrialRecords:
    """Per-trial outcome of a lockstep batch."""

    distance: np.ndarray
    """(K, steps + 1) handle-to-target distance along the handle's motion, from reset to the last step."""
    success_any: np.ndarray
    """(K,) within tolerance at any step."""
    success_final: np.ndarray
    """(K,) within tolerance at the last step."""
    metaworld_success_any: np.ndarray
    metaworld_success_final: np.ndarray
    frames: list[np.ndarray] | None = None
    """Camera images of the ``frames_of`` trial, when asked for."""
    probe_agree: np.ndarray | None = None
    """(K, bins) random moves whose signal had the sign of the true change of distance (see
    ``probe_counts``), by the distance to the goal before the move (``PROBE_DISTANCE_EDGES``)."""
    probe_count: np.ndarray | None = None
    """(K, bins) random moves that changed the distance (by more than ``PROBE_MIN_PROGRESS``) and got a
    nonzero signal: the moves the controller's gradient is estimated from."""
    gradient_agree: np.ndarray | None = None
    """(K, bins) as ``probe_agree``, for the gradient moves (and their repeats, ``ControllerConfig.follow``):
    the paper's controller does not read their signal; ``follow`` does."""
    gradient_count: np.ndarray | None = None
    stopped_at_success: bool = False
    """The trials ended at the step where the last of them first succeeded (``stop_at_success``):
    the last-step figures were not measured."""


PROBE_MIN_PROGRESS = 1e-4
"""A random move counts in the signal agreement when it changed the distance by more than this (m)."""
PROBE_DISTANCE_EDGES = (0.0, 0.05, 0.1, 0.2, 0.5, float("inf"))
"""Bins (m) of the distance to the goal before a random move, for the signal agreement by distance."""
PROBE_DISTANCE_LABELS = ("< 5 cm", "5-10 cm", "10-20 cm", "20-50 cm", ">= 50 cm")


def probe_counts(signal: np.ndarray, progress: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(agreeing, counted) per trial for one scored move: the signal (K,) or per axis (K, 3; summed)
    against the true progress (K,), the decrease of the distance to the goal."""
    signal = np.asarray(signal, dtype=np.float64)
    total = signal.sum(axis=1) if signal.ndim == 2 else signal
    counted = (np.abs(progress) > PROBE_MIN_PROGRESS) & (total != 0)
    return counted & (np.sign(total) == np.sign(progress)), counted


def run_trials(
    world,
    scorer,
    variations,
    steps: int,
    tolerance: float,
    config: ControllerConfig,
    rng,
    stop=None,
    frames_of: int | None = None,
    frame_every: int = 5,
    on_step=None,
    stop_at_success: bool = False,
) -> TrialRecords | None:
    """Run ``len(variations)`` trials of ``steps`` control steps in lockstep (None if ``stop`` was raised).

    ``rng``: one Generator or one per trial (see ``RandomizedController``). ``frames_of``: the
    row of a trial whose camera image is kept every ``frame_every`` steps (``TrialRecords.frames``).
    ``on_step(step, observation, command)``: called with every observation, from the first (step 0,
    command None) to the last, and the command that led to it (recording controller moves).
    ``stop_at_success``: a trial that has succeeded at some step is retired (a world with
    ``retire`` no longer steps or renders it, a CLIP scorer no longer encodes it) and the batch
    ends once every trial has; any-step figures are unchanged, the last step is then not the
    episode's, and the signal agreement counts each trial's moves up to its first success.
    """
    observation = world.reset(variations)
    if on_step is not None:
        on_step(0, observation, None)
    if hasattr(scorer, "seed"):  # a scorer with random draws of its own (NoiseScorer)
        scorer.seed(rng, world.trials)
    scorer.reset(observation)
    controller = RandomizedController(config, world.trials, rng)
    controller.reset(observation.robot, observation.object)
    distances = [observation.success_distance]
    metaworld_any = np.zeros(world.trials, dtype=bool)
    frames = [world.snapshot(frames_of)] if frames_of is not None else None
    agree = np.zeros((world.trials, len(PROBE_DISTANCE_LABELS)), dtype=np.int64)
    count = np.zeros_like(agree)
    gradient_agree, gradient_count = np.zeros_like(agree), np.zeros_like(agree)
    rows = np.arange(world.trials)
    succeeded = observation.success_distance <= tolerance
    retire = stop_at_success and hasattr(world, "retire")
    stopped_at_success = False
    for step in range(1, steps + 1):
        if stop_at_success and succeeded.all():
            stopped_at_success = True
            break
        if retire and succeeded.any():
            world.retire(succeeded)
            stopped_at_success = True  # a retired trial's last step is not the episode's
        if stop:
            return None
        signal = scorer.signal(observation)
        if step > 1:  # this signal scores the move just made: random (probe) or gradient (or repeated)
            before, after = distances[-2], distances[-1]
            right, counted = probe_counts(signal, before - after)
            bins = np.searchsorted(PROBE_DISTANCE_EDGES[1:-1], before, side="right")
            probe = controller.last_move_random
            agree[rows, bins] += right & probe
            count[rows, bins] += counted & probe
            gradient_agree[rows, bins] += right & ~probe
            gradient_count[rows, bins] += counted & ~probe
        command = controller.step(signal, observation.robot, observation.object)
        world.act(command)
        observation = world.observe()
        if on_step is not None:
            on_step(step, observation, command)
        distances.append(observation.success_distance)
        succeeded |= observation.success_distance <= tolerance
        metaworld_any |= observation.metaworld_success
        if frames is not None and (step % frame_every == 0 or step == steps):
            frames.append(world.snapshot(frames_of))
    distance = np.stack(distances, axis=1)
    return TrialRecords(
        distance=distance,
        success_any=(distance <= tolerance).any(axis=1),
        success_final=distance[:, -1] <= tolerance,
        metaworld_success_any=metaworld_any,
        metaworld_success_final=observation.metaworld_success,
        frames=frames,
        probe_agree=agree,
        probe_count=count,
        gradient_agree=gradient_agree,
        gradient_count=gradient_count,
        stopped_at_success=stopped_at_success,
    )
