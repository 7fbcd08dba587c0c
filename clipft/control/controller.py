"""The paper's CLIP feature-based randomized controller (section 3.2, simulation details 4.2).

Robot-agnostic and vectorised over K trials run in lockstep. Per control step t and axis i:

- a *signal* numerator S_i[t]: for a CLIP scorer S_i = R1[t] - R2[t] (the same for every axis),
  R_j = cos(h[t] - h[t-1], g_j); for the Goal oracle S_i = -(|r_i - x_i,o[t]|^2 - |r_i - x_i,o[t-1]|^2);
- dV_i = S_i / (x_i,R[t] - x_i,R[t-1])  (paper eq. grad; 0 where the robot did not move);
- approach term (eq. grad2): dV_i -= (|x_i,o - x_i,R|^2[t] - |x_i,o - x_i,R|^2[t-1]) / (x_i,R[t] - x_i,R[t-1]),
  with x_o replaced by x_o + [0, 0, lift] while the robot is stuck (eq. des-pos: it travelled
  less than delta_e over the last ``stuck_window`` steps and the object moved less than delta_o
  from its start);
- clip: dV_i in [-lambda_i, lambda_i] (eq. grad3);
- u_i = c Delta_i (Delta = +-1, p = 0.5) on odd steps, u_i = alpha dV_i / (sqrt(v_i) + eps) on even
  steps, v_i = beta v_i + (1 - beta) dV_i^2 (RMSprop, eqs. rmsprop1-2; v is updated on the even
  steps, where the gradient estimated from the preceding random move is used).

Where the paper is ambiguous the choices are documented in ``ControllerConfig``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class ControllerConfig:
    """Gains and switches of the randomized controller (defaults: the paper's simulation values)."""

    c: float = 0.2
    """Amplitude of the random move on odd steps."""
    alpha: float = 1.0
    """RMSprop step size."""
    beta: float = 0.5
    """RMSprop decay of the squared-gradient average."""
    epsilon: float = 1e-8
    """RMSprop epsilon."""
    limits: list[float] = field(default_factory=lambda: [1.0, 1.0, 0.1])
    """lambda_i: per-axis clip of dV (paper: [1.0, 1.0, 0.1])."""
    signal_gain: float = 1.0
    """Multiplies the scorer's signal before dV (1: the paper; 0: approach and random moves only, an ablation)."""
    random_sign: bool = False
    """Not the paper's, an ablation: each step's signal gets a random sign per trial (drawn from the
    trial's generator), its size kept: what the signal's size alone earns the controller, so that a
    column's success can be told from the perturbation any signal of that size makes."""
    signal_radius: float = 0.0
    """Use the scorer's signal only while the end effector is within this distance (m) of the
    object; farther away the approach term alone steers (0: always, the paper). Not the paper's:
    a scorer that reads the arm's own motion as task progress misleads the search before contact."""
    approach: bool = True
    """Add the term that pulls the end effector to the object (eq. grad2)."""
    stuck_escape: bool = True
    """Aim 'lift' above the object while the robot is stuck (eq. des-pos)."""
    delta_e: float = 0.02
    """Stuck when the robot travelled less than this (m) over the last stuck_window steps..."""
    delta_o: float = 0.05
    """...and the object is within this distance (m) of its start."""
    stuck_window: int = 10
    """Steps in the paper's 'last 1.0 s' (0.1 s control steps)."""
    lift: float = 0.05
    """Height (m) above the object aimed at while stuck."""
    rmsprop: bool = True
    """Scale the gradient with RMSprop (off: f(dV) = alpha dV, the original randomized control)."""
    sign_steps: bool = False
    """Not the paper's: each gradient move is alpha sign(dV) per axis, a fixed step in the estimated
    direction, in place of RMSprop's alpha dV / sqrt(v), whose size follows the signal's (it shrinks
    near the goal, where a scalar signal's change is small; ``rmsprop`` is then unused), and dV is
    divided by the commanded move instead of the measured one: an axis on which the probe was stopped
    (by a wall, by the yellow box) still gets a step, back out of the contact where the signal says
    the probe hurt. With follow, a step the signal reads as helping is repeated."""
    probe_one_axis: bool = False
    """Not the paper's: each random move is +-c along one axis drawn at random (the others still), and
    the next gradient move steps along that axis alone. A scalar signal (a CLIP scorer's R1 - R2, the
    same numerator for every axis) then scores the one axis that moved, where the paper's move of all
    axes at once gives every axis an estimate as large, whichever moved the object."""
    random_moves: bool = True
    """Alternate random and gradient moves (off: gradient moves only, estimated from the last move)."""
    min_displacement: float = 1e-9
    """Robot displacements below this count as no move (dV = 0 on that axis)."""
    follow: bool = False
    """Not the paper's: read each gradient move's own signal (the paper discards it: the next move
    is random whatever it says). Where it says the move went towards T1 (the signal, summed over
    the axes, > 0), repeat the move instead of the next random move, and read the repeat the same
    way; otherwise the paper's alternation resumes with a random move. With the paper's gains a
    gradient move is the speed clamp, larger than a random move (5x on the chair twin's linear
    input, 2.5x on the box twin), and a scorer reads larger moves more reliably; a move stopped by
    a wall or an obstacle shows no change, reads 0 and ends the run.
    Trials then leave the lockstep's common phase; RMSprop's average is updated on gradient moves
    only. False: the paper's alternation."""

    def validate(self) -> None:
        if self.c <= 0 or self.alpha <= 0 or self.epsilon <= 0:
            raise ValueError("controller c, alpha and epsilon must be > 0")
        if not 0 <= self.beta < 1:
            raise ValueError(f"controller beta must be in [0, 1), got {self.beta}")
        if len(self.limits) != 3 or min(self.limits) <= 0:
            raise ValueError(f"controller limits must be three positive numbers, got {self.limits}")
        if self.stuck_window < 1:
            raise ValueError("controller stuck_window must be >= 1")
        if self.follow and not self.random_moves:
            raise ValueError("controller follow repeats gradient moves between random ones: it needs random_moves")
        if self.signal_radius < 0:
            raise ValueError(f"controller signal_radius must be >= 0 (0: off), got {self.signal_radius}")


def divide_by_displacement(numerator: np.ndarray, displacement: np.ndarray, minimum: float) -> np.ndarray:
    """numerator / displacement per axis, 0 where the robot did not move along that axis."""
    moved = np.abs(displacement) > minimum
    return np.where(moved, numerator / np.where(moved, displacement, 1.0), 0.0)


def goal_signal(target: np.ndarray, object_now: np.ndarray, object_before: np.ndarray) -> np.ndarray:
    """The Goal oracle's numerator per axis: -(|r_i - x_i,o[t]|^2 - |r_i - x_i,o[t-1]|^2).

    The paper prints the object displacement as its denominator; that is 0/0 on most steps
    and otherwise reduces to 2(r - x_o), no gradient of the robot's move. Dividing by the
    robot displacement, as the CLIP form does, is what the controller applies.
    """
    return -((target - object_now) ** 2 - (target - object_before) ** 2)


class RandomizedController:
    """K trials of the randomized controller in lockstep (arrays of shape (K, 3))."""

    def __init__(self, config: ControllerConfig, trials: int, rng):
        """``rng``: one numpy Generator for all trials, or one per trial (then a trial's random
        moves do not depend on which other trials share its lockstep batch)."""
        config.validate()
        self.config = config
        self.trials = trials
        self.rng = rng
        if not isinstance(rng, np.random.Generator) and len(rng) != trials:
            raise ValueError(f"rng: one Generator or one per trial ({trials}), got {len(rng)}")
        self.limits = np.asarray(config.limits, dtype=np.float64)

    def reset(self, robot: np.ndarray, obj: np.ndarray) -> None:
        """Start all trials from their first observation (robot and object positions, (K, 3))."""
        self.step_index = 0
        self.robot_before = np.array(robot, dtype=np.float64)
        self.object_before = np.array(obj, dtype=np.float64)
        self.object_start = np.array(obj, dtype=np.float64)
        self.v = np.zeros((self.trials, 3))
        self.robot_history = [self.robot_before.copy()]
        self.last_dv = np.zeros((self.trials, 3))
        self.stuck = np.zeros(self.trials, dtype=bool)
        self.random_next = np.full(self.trials, self.config.random_moves)
        """Per trial: whether its next move is random (or, with ``follow``, a repeat of a gradient move)."""
        self.last_move_random = np.zeros(self.trials, dtype=bool)
        """Per trial: whether the last command was a random move (so the next signal scores it)."""
        self.last_move_follow = np.zeros(self.trials, dtype=bool)
        """Per trial: whether the last command repeated a gradient move (``follow``)."""
        self.last_command = np.zeros((self.trials, 3))

    def _draw(self, rows: np.ndarray, shape: tuple[int, ...], draw) -> np.ndarray:
        """(K, *shape) values of ``draw(generator, size)`` for the trials in ``rows`` (0 elsewhere). One
        Generator draws for every trial; with one per trial, only the rows' generators draw, so a trial's
        draws do not depend on which other trials share its batch."""
        if isinstance(self.rng, np.random.Generator):
            return draw(self.rng, (self.trials, *shape))
        values = np.zeros((self.trials, *shape))
        for row in np.flatnonzero(rows):
            values[row] = draw(self.rng[row], shape)
        return values

    def _signs(self, rows: np.ndarray, width: int) -> np.ndarray:
        """(K, width) random +-1 for the trials in ``rows`` (0 elsewhere)."""
        return self._draw(rows, (width,), lambda generator, size: generator.choice([-1.0, 1.0], size=size))

    def _one_axis(self, rows: np.ndarray) -> np.ndarray:
        """(K, 3) one-hot of an axis drawn per trial in ``rows`` (the first axis elsewhere)."""
        axes = self._draw(rows, (), lambda generator, size: generator.integers(3, size=size))
        return np.eye(3)[axes.astype(int)]

    def _approach_targets(self, robot: np.ndarray, obj: np.ndarray) -> np.ndarray:
        """x_o, or x_o + [0, 0, lift] for stuck trials (eq. des-pos)."""
        config = self.config
        history = np.stack(self.robot_history[-(config.stuck_window + 1) :])  # (W+1, K, 3)
        travelled = (
            np.linalg.norm(np.diff(history, axis=0), axis=2).sum(axis=0) if len(history) > 1 else np.zeros(self.trials)
        )
        window_full = len(history) > config.stuck_window
        self.stuck = (
            config.stuck_escape
            & window_full
            & (travelled < config.delta_e)
            & (np.linalg.norm(obj - self.object_start, axis=1) < config.delta_o)
        )
        return obj + self.stuck[:, None] * np.array([0.0, 0.0, config.lift])

    def gradient(self, signal: np.ndarray, robot: np.ndarray, obj: np.ndarray) -> np.ndarray:
        """dV (K, 3) from the signal numerator of the last move (eqs. grad, grad2, grad3)."""
        config = self.config
        displacement = self.last_command if config.sign_steps else robot - self.robot_before
        dv = divide_by_displacement(np.broadcast_to(signal, robot.shape), displacement, config.min_displacement)
        if config.approach:
            target = self._approach_targets(robot, obj)
            before = self.object_before + self.stuck[:, None] * np.array([0.0, 0.0, config.lift])
            change = (target - robot) ** 2 - (before - self.robot_before) ** 2
            dv = dv - divide_by_displacement(change, displacement, config.min_displacement)
        return np.clip(dv, -self.limits, self.limits)

    def step(self, signal: np.ndarray, robot: np.ndarray, obj: np.ndarray) -> np.ndarray:
        """The next command u (K, 3) given this step's signal (K,) or (K, 3) and positions (K, 3)."""
        config = self.config
        robot = np.asarray(robot, dtype=np.float64)
        obj = np.asarray(obj, dtype=np.float64)
        signal = np.asarray(signal, dtype=np.float64)
        if signal.ndim == 1:
            signal = signal[:, None]
        signal = config.signal_gain * signal
        if config.random_sign:
            signal = signal * self._signs(np.ones(self.trials, dtype=bool), 1)
        if config.signal_radius > 0:
            near = np.linalg.norm(robot - obj, axis=1) <= config.signal_radius
            signal = signal * near[:, None]
        self.robot_history.append(robot.copy())
        self.step_index += 1
        dv = self.gradient(signal, robot, obj)
        if config.probe_one_axis:  # only the axis the last move probed has an estimate
            dv = dv * (self.last_command != 0)
        self.last_dv = dv
        random_rows = self.random_next.copy()
        follow_rows = np.zeros(self.trials, dtype=bool)
        if config.follow and self.step_index > 1:  # the last move of a random_next trial was a gradient move
            follow_rows = random_rows & (signal.sum(axis=1) > 0)
            random_rows &= ~follow_rows
        gradient_rows = ~(random_rows | follow_rows)
        command = np.zeros((self.trials, 3))
        if gradient_rows.any():
            if config.sign_steps:
                step = config.alpha * np.sign(dv)
            elif config.rmsprop:
                self.v = np.where(gradient_rows[:, None], config.beta * self.v + (1 - config.beta) * dv**2, self.v)
                step = config.alpha * dv / (np.sqrt(self.v) + config.epsilon)
            else:
                step = config.alpha * dv
            command = np.where(gradient_rows[:, None], step, command)
        if random_rows.any():
            moves = config.c * self._signs(random_rows, 3)
            if config.probe_one_axis:
                moves = moves * self._one_axis(random_rows)
            command = np.where(random_rows[:, None], moves, command)
        command = np.where(follow_rows[:, None], self.last_command, command)
        self.last_move_random = random_rows
        self.last_move_follow = follow_rows
        self.random_next = ~random_rows & config.random_moves  # without random moves: never
        self.last_command = command
        self.robot_before = robot
        self.object_before = obj
        return command
