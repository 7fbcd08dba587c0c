"""Adapters that put LeRobot's own robots behind clipft's two action interfaces.

- :class:`EndEffectorArm` (``clipft_ee_arm``): any LeRobot arm with joint-position control, driven
  by end-effector ``delta_x`` / ``delta_y`` moves through LeRobot's kinematics (placo + URDF):
  forward kinematics gives the end effector's position (the held object's, rigidly attached),
  inverse kinematics turns the moved pose into joint targets.
- :class:`DiffDriveBase` (``clipft_diff_drive``): any LeRobot base with ``linear.vel`` /
  ``angular.vel`` actions, in m/s and rad/s, with a fixed camera and a dead-reckoned pose of the
  carried object (the same observation as the chair twin: x, y of the object, theta).

Both clamp every command (workspace and step, speed and turn rate) before the wrapped robot sees
it, so :class:`clipft.robots.safety.SafeSession` and ``clipft run`` / ``clipft record`` treat them
like the twins.
"""

from __future__ import annotations

import logging
import time

import numpy as np
from lerobot.robots import Robot
from lerobot.utils.errors import DeviceAlreadyConnectedError, DeviceNotConnectedError

from clipft.robots.config_robots import DiffDriveBaseConfig, EndEffectorArmConfig, wrapped_config
from clipft.robots.safety import LostFrame, clamp_step, clamp_velocity
from clipft.sim.rearrange import integrate_unicycle

log = logging.getLogger(__name__)


def _camera_keys(features: dict) -> list[str]:
    return [key for key, value in features.items() if isinstance(value, tuple) and len(value) == 3]


def _read_frame(camera, key: str) -> np.ndarray:
    frame = camera.async_read() if hasattr(camera, "async_read") else camera.read()
    if frame is None:
        raise LostFrame(f"camera {key} returned no frame")
    return frame


class _Adapter(Robot):
    """Shared part: one wrapped LeRobot robot, built from the adapter's ``arm``/``base`` options."""

    role: str

    def __init__(self, config, robot: Robot | None = None):
        super().__init__(config)
        self.config = config
        self._inner_robot = robot
        """The wrapped robot; built from the config at connect when not given (tests pass a fake)."""

    @property
    def inner(self) -> Robot:
        if self._inner_robot is None:
            from lerobot.robots.utils import make_robot_from_config

            self._inner_robot = make_robot_from_config(wrapped_config(getattr(self.config, self.role), self.role))
        return self._inner_robot

    @property
    def is_connected(self) -> bool:
        return self._inner_robot is not None and self._inner_robot.is_connected

    @property
    def is_calibrated(self) -> bool:
        return self.inner.is_calibrated

    def calibrate(self) -> None:
        self.inner.calibrate()

    def configure(self) -> None:
        self.inner.configure()

    def _require_connection(self) -> None:
        if not self.is_connected:
            raise DeviceNotConnectedError(f"{self} is not connected")


class EndEffectorArm(_Adapter):
    """A LeRobot arm moved by end-effector x/y deltas (m, its base frame) at a held height and orientation.

    Observation: x, y, z of the end effector (forward kinematics of the measured joints) and the
    arm's camera images. Action: ``delta_x``, ``delta_y`` (m), clamped to the workspace and step;
    a target the inverse kinematics cannot reach within ``ik_tolerance`` is not sent.
    """

    config_class = EndEffectorArmConfig
    name = "clipft_ee_arm"
    role = "arm"

    def __init__(self, config: EndEffectorArmConfig, robot: Robot | None = None, kinematics=None):
        """``robot``, ``kinematics``: a wrapped arm and an object with LeRobot's ``RobotKinematics``
        interface (``forward_kinematics(deg) -> 4x4``, ``inverse_kinematics(deg, 4x4) -> deg``)
        to use instead of those built from the config."""
        super().__init__(config, robot)
        self.kinematics = kinematics
        self.motor_names: list[str] = []
        self._hold: np.ndarray | None = None
        self._joints: dict[str, float] | None = None

    @property
    def observation_features(self) -> dict:
        cameras = {key: self.inner.observation_features[key] for key in _camera_keys(self.inner.observation_features)}
        return {"x": float, "y": float, "z": float, **cameras}

    @property
    def action_features(self) -> dict:
        return {"delta_x": float, "delta_y": float}

    def zero_action(self) -> dict:
        return {"delta_x": 0.0, "delta_y": 0.0}

    def connect(self, calibrate: bool = True) -> None:
        if self.is_connected:
            raise DeviceAlreadyConnectedError(f"{self} is already connected")
        self.config.validate()
        joints = [key[: -len(".pos")] for key in self.inner.action_features if key.endswith(".pos")]
        if not joints:
            raise ValueError(
                f"{self.inner}: its actions have no '<motor>.pos' joint positions; clipft_ee_arm wraps position-controlled arms"
            )
        self.motor_names = list(self.config.motor_names) or [name for name in joints if name != "gripper"]
        missing = sorted(set(self.motor_names) - set(joints))
        if missing:
            raise ValueError(f"motor_names {missing} are not joints of {self.inner} (it has {joints})")
        if self.kinematics is None:
            self.kinematics = self._lerobot_kinematics()
        self.inner.connect(calibrate)
        self._joints = None
        pose = self._pose(self._read_joints())
        self._hold = pose  # height and orientation kept for every move
        log.info("%s: end effector at %s m, held at this height and orientation", self, np.round(pose[:3, 3], 4))

    def _lerobot_kinematics(self):
        from pathlib import Path

        if not self.config.urdf_path or not Path(self.config.urdf_path).is_file():
            raise ValueError(
                f"clipft_ee_arm needs --robot.urdf_path, the arm's URDF file (got {self.config.urdf_path!r})"
            )
        try:
            from lerobot.model.kinematics import RobotKinematics

            return RobotKinematics(self.config.urdf_path, self.config.target_frame, self.motor_names)
        except ImportError as error:
            raise ImportError(
                "clipft_ee_arm uses LeRobot's kinematics, which needs placo: pip install placo"
            ) from error

    def _read_joints(self, observation: dict | None = None) -> dict[str, float]:
        observation = observation if observation is not None else self.inner.get_observation()
        self._joints = {key: float(value) for key, value in observation.items() if key.endswith(".pos")}
        return self._joints

    def _vector(self, joints: dict[str, float]) -> np.ndarray:
        return np.array([joints[f"{name}.pos"] for name in self.motor_names], dtype=np.float64)

    def _pose(self, joints: dict[str, float]) -> np.ndarray:
        return np.asarray(self.kinematics.forward_kinematics(self._vector(joints)), dtype=np.float64)

    def get_observation(self) -> dict:
        self._require_connection()
        raw = self.inner.get_observation()
        x, y, z = self._pose(self._read_joints(raw))[:3, 3]
        observation = {"x": float(x), "y": float(y), "z": float(z)}
        for key in _camera_keys(self.inner.observation_features):
            if raw.get(key) is None:
                raise LostFrame(f"camera {key} returned no frame")
            observation[key] = raw[key]
        return observation

    def send_action(self, action: dict) -> dict:
        self._require_connection()
        joints = self._joints if self._joints is not None else self._read_joints()
        position = self._pose(joints)[:3, 3]
        delta = clamp_step(position, [action["delta_x"], action["delta_y"]], self.config.workspace)
        if not np.any(np.abs(delta) > 1e-6):
            return {"delta_x": 0.0, "delta_y": 0.0}
        target = self._hold.copy()
        target[:2, 3] = position[:2] + delta
        solution = np.asarray(self.kinematics.inverse_kinematics(self._vector(joints), target), dtype=np.float64)
        reached = np.asarray(self.kinematics.forward_kinematics(solution), dtype=np.float64)[:3, 3]
        error = float(np.linalg.norm(reached - target[:3, 3]))
        if error > self.config.ik_tolerance:
            log.warning("%s: target %s m unreachable (IK off by %.1f mm); not moved", self, target[:3, 3], error * 1000)
            return {"delta_x": 0.0, "delta_y": 0.0}
        command = {f"{name}.pos": float(value) for name, value in zip(self.motor_names, solution, strict=True)}
        for key, value in joints.items():  # joints outside the chain (the gripper) stay where they are
            command.setdefault(key, value)
        self.inner.send_action(command)
        self._joints = None  # the next move starts from a fresh reading
        return {"delta_x": float(delta[0]), "delta_y": float(delta[1])}

    def disconnect(self) -> None:
        self._require_connection()
        self.inner.disconnect()


class DiffDriveBase(_Adapter):
    """A LeRobot wheeled base (``linear.vel``/``angular.vel``) carrying the object ahead of its axle.

    Observation: x, y (the object's, m), theta (heading, rad) by dead reckoning of the commands
    sent, and the fixed camera's image. Action: ``linear.vel`` (m/s), ``angular.vel`` (rad/s),
    clamped, sent in the base's units, held until the next action.
    """

    config_class = DiffDriveBaseConfig
    name = "clipft_diff_drive"
    role = "base"

    def __init__(self, config: DiffDriveBaseConfig, robot: Robot | None = None, clock=time.monotonic):
        super().__init__(config, robot)
        self.cameras: dict = {}
        self._clock = clock
        self._pose = np.asarray(config.start_pose, dtype=np.float64)
        self._command = (0.0, 0.0)
        self._since = None

    @property
    def observation_features(self) -> dict:
        if self.config.cameras:
            cameras = {key: (camera.height, camera.width, 3) for key, camera in self.config.cameras.items()}
        else:
            cameras = {
                key: self.inner.observation_features[key] for key in _camera_keys(self.inner.observation_features)
            }
        return {"x": float, "y": float, "theta": float, **cameras}

    @property
    def action_features(self) -> dict:
        return {"linear.vel": float, "angular.vel": float}

    def zero_action(self) -> dict:
        return {"linear.vel": 0.0, "angular.vel": 0.0}

    def connect(self, calibrate: bool = True) -> None:
        if self.is_connected:
            raise DeviceAlreadyConnectedError(f"{self} is already connected")
        self.config.validate()
        missing = {"linear.vel", "angular.vel"} - set(self.inner.action_features)
        if missing:
            raise ValueError(
                f"{self.inner} has no {sorted(missing)} actions; clipft_diff_drive wraps velocity-driven bases"
            )
        from lerobot.cameras.utils import make_cameras_from_configs

        self.inner.connect(calibrate)
        self.cameras = make_cameras_from_configs(self.config.cameras)
        for camera in self.cameras.values():
            camera.connect()
        self._pose = np.asarray(self.config.start_pose, dtype=np.float64)
        self._command = (0.0, 0.0)
        self._since = self._clock()

    def _advance(self) -> None:
        """Dead reckoning: the axle pose after the current command held since the last update."""
        now = self._clock()
        self._pose = integrate_unicycle(self._pose, *self._command, now - self._since)
        self._since = now

    @property
    def pose(self) -> np.ndarray:
        """The axle's dead-reckoned x, y (m) and heading (rad)."""
        return self._pose.copy()

    def get_observation(self) -> dict:
        self._require_connection()
        raw = self.inner.get_observation()
        self._advance()
        x, y, heading = self._pose
        offset = self.config.object_offset
        observation = {
            "x": float(x + offset * np.cos(heading)),
            "y": float(y + offset * np.sin(heading)),
            "theta": float(heading),
        }
        if self.cameras:
            for key, camera in self.cameras.items():
                observation[key] = _read_frame(camera, key)
        else:
            for key in _camera_keys(self.inner.observation_features):
                if raw.get(key) is None:
                    raise LostFrame(f"camera {key} returned no frame")
                observation[key] = raw[key]
        return observation

    def send_action(self, action: dict) -> dict:
        self._require_connection()
        linear, angular = clamp_velocity(
            action["linear.vel"], action["angular.vel"], self.config.max_linear, self.config.max_angular
        )
        self._advance()
        self.inner.send_action(
            {"linear.vel": linear / self.config.linear_unit, "angular.vel": angular / self.config.angular_unit}
        )
        self._command = (linear, angular)
        return {"linear.vel": linear, "angular.vel": angular}

    def disconnect(self) -> None:
        self._require_connection()
        try:
            self.inner.send_action({"linear.vel": 0.0, "angular.vel": 0.0})
        finally:
            for camera in self.cameras.values():
                if camera.is_connected:
                    camera.disconnect()
            self.inner.disconnect()
