"""One LeRobot robot behind the controller's world interface (``clipft run``), in real time.

The same :func:`clipft.control.closed_loop.run_trials` that evaluates K simulated trials drives one
robot: ``observe`` reads the robot (its position by forward kinematics or odometry), the camera
image and the object's position (the robot's own, since it carries the object, or a fiducial
marker); ``act`` turns the controller's per-axis command into the robot's action
(arm: ``delta_x``/``delta_y`` in metres; base: ``linear.vel``/``angular.vel``) and waits out the
task's control period. The robot's safety clamps apply inside ``send_action``.

For a base the controller's axes are the object's displacement along and across the heading
(see :mod:`clipft.sim.rearrange`): the world accumulates them from successive observations.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from clipft.control.sim_world import WorldObservation
from clipft.robots.robots import CAMERA_KEY
from clipft.robots.safety import LostFrame
from clipft.sim.rearrange import along_and_across, success_distance


class ControlPeriod:
    """Holds a fixed control period in real time: ``wait()`` sleeps out what is left of the current
    period (nothing after an overrun, whose lost time is not made up) and starts the next one."""

    def __init__(self, period_s: float, clock=time.monotonic, sleep=time.sleep):
        self.period_s = period_s
        self._clock, self._sleep = clock, sleep
        self.start()

    def start(self) -> None:
        self._deadline = self._clock() + self.period_s

    def wait(self) -> None:
        if self.period_s <= 0:
            return
        remaining = self._deadline - self._clock()
        if remaining > 0:
            self._sleep(remaining)
        self._deadline = max(self._deadline, self._clock()) + self.period_s


@dataclass
class PositionSource:
    """Where the object's position comes from: ``robot`` (rigidly attached: the robot's own) or
    ``marker`` (a fiducial marker of ``marker_id`` at ``height`` m, through ``source``)."""

    kind: str = "robot"
    marker_id: int = 0
    source: object | None = None
    """A :class:`clipft.robots.fiducial.MarkerPositionSource` for kind ``marker``."""
    heading_offset: float | None = None
    """For a base with kind ``marker``: its heading is the marker's (its top edge's direction) plus
    this offset (rad), instead of the robot's own (dead-reckoned) theta. None: the robot's own."""


class RobotWorld:
    """A one-trial world over a connected LeRobot robot; ``target`` is the goal (for the Goal oracle
    and the success rule; a real robot's is captured once with ``clipft goal``)."""

    def __init__(
        self,
        robot,
        task_name: str,
        target: np.ndarray,
        position: PositionSource | None = None,
        period_s: float = 0.0,
        camera_key: str = CAMERA_KEY,
        clock=time.monotonic,
        sleep=time.sleep,
    ):
        self.robot = robot
        self.task_name = task_name
        self.target = np.asarray(target, dtype=np.float64).reshape(3)
        self.position = position or PositionSource()
        self.period = ControlPeriod(period_s, clock, sleep)
        self.camera_key = camera_key
        self.base = "linear.vel" in robot.action_features
        self._control = np.zeros(3)
        self._before = None
        self.image = None

    @property
    def trials(self) -> int:
        return 1

    def reset(self, variations=None) -> WorldObservation:
        self._control = np.zeros(3)
        self._before = None
        self.period.start()
        return self.observe()

    def observe(self) -> WorldObservation:
        raw = self.robot.get_observation()
        image = raw.get(self.camera_key)
        if image is None:
            raise LostFrame(f"observation has no camera frame {self.camera_key!r}")
        self.image = np.asarray(image)
        robot = np.array([raw["x"], raw["y"], raw.get("z", 0.0)], dtype=np.float64)
        marker_heading = None
        if self.position.kind == "marker" and self.base and self.position.heading_offset is not None:
            obj, yaw = self.position.source.pose(self.image, self.position.marker_id)
            marker_heading = yaw + self.position.heading_offset
        elif self.position.kind == "marker":
            obj = self.position.source.position(self.image, self.position.marker_id)
        else:
            obj = robot.copy()
        control = robot
        if self.base:
            heading = float(raw["theta"]) if marker_heading is None else marker_heading
            if self._before is not None:
                previous, previous_heading = self._before
                self._control[:2] += along_and_across(obj[:2] - previous[:2], previous_heading)
            self._before = (obj.copy(), heading)
            control = self._control.copy()
        distance = success_distance(self.task_name, obj, self.target)
        return WorldObservation(
            robot=control[None],
            object=obj[None],
            target=self.target[None],
            images=self.image[None],
            success_distance=np.array([distance]),
            metaworld_success=np.zeros(1, dtype=bool),
        )

    def snapshot(self, row: int) -> np.ndarray:
        return self.image

    def act(self, commands: np.ndarray) -> None:
        command = np.asarray(commands, dtype=np.float64).reshape(-1)
        if self.base:
            action = {"linear.vel": float(command[0]), "angular.vel": float(command[1])}
        else:
            action = {"delta_x": float(command[0]), "delta_y": float(command[1])}
        self.robot.send_action(action)
        self.period.wait()  # hold the task's control period (real time)

    def close(self) -> None:
        pass
