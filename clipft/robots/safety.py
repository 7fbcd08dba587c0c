"""Safety for robots driven by the controller: workspace and speed clamps, and a stop on any failure.

Every command a clipft robot receives passes :func:`clamp_step` (an arm's end-effector move) or
:func:`clamp_velocity` (a base's velocities) first, and a session (:class:`SafeSession`) sends the
robot's zero command and disconnects it on Ctrl-C, on an error, or on a lost camera frame.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

log = logging.getLogger(__name__)


class LostFrame(RuntimeError):
    """The camera returned no image: the controller must not act blind."""


@dataclass
class Workspace:
    """Axis-aligned bounds (m) the end effector must stay in, and its largest move per command."""

    x: tuple[float, float] = (-0.22, 0.22)
    y: tuple[float, float] = (0.12, 0.32)
    max_step: float = 0.05
    """Largest move (m) along each axis per command."""

    def validate(self) -> None:
        for name in ("x", "y"):
            low, high = getattr(self, name)
            if not low < high:
                raise ValueError(f"workspace.{name} must be (low, high) with low < high, got {(low, high)}")
        if self.max_step <= 0:
            raise ValueError(f"workspace.max_step must be > 0, got {self.max_step}")


def clamp_step(position: np.ndarray, delta: np.ndarray, workspace: Workspace) -> np.ndarray:
    """The move (dx, dy) actually allowed from ``position``: each axis limited to max_step, the
    target kept inside the workspace."""
    delta = np.clip(np.asarray(delta, dtype=np.float64)[:2], -workspace.max_step, workspace.max_step)
    target = np.asarray(position, dtype=np.float64)[:2] + delta
    target = np.array([np.clip(target[0], *workspace.x), np.clip(target[1], *workspace.y)])
    return target - np.asarray(position, dtype=np.float64)[:2]


def clamp_velocity(linear: float, angular: float, max_linear: float, max_angular: float) -> tuple[float, float]:
    """A base's (linear m/s, angular rad/s) command limited to its speed clamps."""
    return float(np.clip(linear, -max_linear, max_linear)), float(np.clip(angular, -max_angular, max_angular))


class SafeSession:
    """``with SafeSession(robot):`` connects the robot, and on leaving, whatever the reason (Ctrl-C,
    an exception, a :class:`LostFrame`), sends its zero command and disconnects it."""

    def __init__(self, robot):
        self.robot = robot

    def __enter__(self):
        if not self.robot.is_connected:
            self.robot.connect()
        return self.robot

    def __exit__(self, kind, error, traceback) -> None:
        try:
            if self.robot.is_connected:
                zero = getattr(self.robot, "zero_action", None)
                if zero is not None:
                    self.robot.send_action(zero())
        except Exception:  # the disconnect below must still happen
            log.exception("sending the zero command failed")
        finally:
            if self.robot.is_connected:
                self.robot.disconnect()
        if kind is not None:
            log.warning("robot stopped and disconnected after %s", kind.__name__)
