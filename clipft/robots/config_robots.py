"""LeRobot configs of clipft's robots (registered on import: ``--robot.type=clipft_sim_arm`` ...)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import lerobot.cameras.opencv  # noqa: F401  (registers the opencv camera type)
import lerobot.cameras.realsense  # noqa: F401  (and realsense)
from lerobot.cameras import CameraConfig
from lerobot.robots import RobotConfig

from clipft.robots.safety import Workspace


@RobotConfig.register_subclass("clipft_sim_arm")
@dataclass
class ClipftSimArmConfig(RobotConfig):
    """The simulated twin of the box-rearrangement arm (clipft.sim.rearrange): end-effector x/y moves."""

    image_size: int = 224
    camera: str = "corner4"
    markers: bool = False
    """Render the scene with ArUco markers (to test the fiducial position source)."""
    seed: int = 0
    variation: int = 0
    """Initial positions of the boxes: variation of the task (as in clipft eval)."""
    workspace: Workspace = field(default_factory=Workspace)
    lose_frame_at: int = 0
    """Fail to return an image at this observation (1-based; 0: never): exercises the safety stop."""


@RobotConfig.register_subclass("clipft_sim_base")
@dataclass
class ClipftSimBaseConfig(RobotConfig):
    """The simulated twin of the chair-rearrangement base: linear.vel / angular.vel commands."""

    image_size: int = 224
    camera: str = "corner4"
    seed: int = 0
    variation: int = 0
    max_linear: float = 0.5
    """Speed clamp, m/s."""
    max_angular: float = 1.0
    """Turn-rate clamp, rad/s."""
    lose_frame_at: int = 0


@RobotConfig.register_subclass("mycobot_280")
@dataclass
class MyCobot280Config(RobotConfig):
    """An Elephant Robotics myCobot 280 driven by end-effector x/y moves over ``pymycobot``.

    The end effector holds the object at a fixed height and orientation (``height_mm``,
    ``orientation_deg``); x/y moves are clamped to ``workspace`` (m, robot base frame).
    """

    port: str = "/dev/ttyUSB0"
    baudrate: int = 115200
    speed: int = 30
    """pymycobot speed, 1-100."""
    height_mm: float = 120.0
    orientation_deg: list[float] = field(default_factory=lambda: [-180.0, 0.0, 0.0])
    move_timeout_s: float = 5.0
    workspace: Workspace = field(default_factory=lambda: Workspace(x=(0.10, 0.26), y=(-0.12, 0.12), max_step=0.03))
    cameras: dict[str, CameraConfig] = field(default_factory=dict)
    """LeRobot cameras, e.g. {front: {type: opencv, index_or_path: 0, width: 640, height: 480, fps: 30}}."""


def _register_lerobot_robot_types() -> None:
    """Import LeRobot's robot configs that the adapters below wrap, so ``--robot.arm.type=so101_follower``
    or ``--robot.base.type=earthrover_mini_plus`` parse (a robot whose SDK is missing is skipped)."""
    import importlib

    for module in (
        "lerobot.robots.so_follower",
        "lerobot.robots.koch_follower",
        "lerobot.robots.omx_follower",
        "lerobot.robots.openarm_follower",
        "lerobot.robots.earthrover_mini_plus",
    ):
        try:
            importlib.import_module(module)
        except Exception:  # noqa: BLE001  (an optional robot's dependency is missing)
            pass


_register_lerobot_robot_types()


def wrapped_config(options: dict[str, Any], role: str) -> RobotConfig:
    """The LeRobot config of the robot an adapter wraps, from its options (``type`` and fields)."""
    import draccus

    if not options or "type" not in options:
        known = ", ".join(sorted(RobotConfig.get_known_choices()))
        raise ValueError(
            f"--robot.{role} needs the wrapped robot's type and options, e.g. '{{type: ...}}'; types: {known}"
        )
    options = dict(options)
    kind = options.pop("type")
    try:
        config_class = RobotConfig.get_choice_class(kind)
    except Exception as error:
        known = ", ".join(sorted(RobotConfig.get_known_choices()))
        raise ValueError(f"--robot.{role}: unknown robot type {kind!r}; known: {known}") from error
    try:
        return draccus.decode(config_class, options)
    except Exception as error:
        raise ValueError(f"--robot.{role} ({kind}): {error}") from error


@RobotConfig.register_subclass("clipft_ee_arm")
@dataclass
class EndEffectorArmConfig(RobotConfig):
    """Any LeRobot arm with joint-position control (``<motor>.pos`` in degrees: so100/so101_follower,
    koch_follower, omx_follower, ...) driven by end-effector x/y moves through LeRobot's own kinematics
    (``lerobot.model.kinematics.RobotKinematics``: placo and the arm's URDF).

    The end effector keeps the height and orientation it has when ``connect`` runs; each action moves
    it by (delta_x, delta_y) in the arm's base frame (m), clamped to ``workspace``. The arm's own
    safety settings (``max_relative_target``) still apply to the joint targets.
    Example: --robot.type=clipft_ee_arm --robot.arm='{type: so101_follower, port: /dev/ttyACM0, cameras: {...}}'
    --robot.urdf_path=SO101/so101_new_calib.urdf
    """

    arm: dict[str, Any] = field(default_factory=dict)
    """The LeRobot arm's own config, ``type`` and its options (a nested robot choice cannot be a flag
    group of a robot): ``--robot.arm='{type: so101_follower, port: /dev/ttyACM0, cameras: {...}}'``."""
    urdf_path: str = ""
    """The arm's URDF (for the SO-100/101: SO-ARM100's ``so101_new_calib.urdf``)."""
    target_frame: str = "gripper_frame_link"
    """The URDF frame whose position is the end effector's (LeRobot's default for the SO arms)."""
    motor_names: list[str] = field(default_factory=list)
    """The joints of the kinematic chain in URDF order; empty: the arm's ``*.pos`` actions except the gripper."""
    workspace: Workspace = field(default_factory=lambda: Workspace(x=(0.15, 0.35), y=(-0.15, 0.15), max_step=0.03))
    """Bounds (m, the arm's base frame) and largest x/y move per command."""
    ik_tolerance: float = 0.005
    """Largest distance (m) between a target and the inverse-kinematics solution's end effector;
    a farther solution is not sent (the arm stays where it is)."""

    def validate(self) -> None:
        arm = wrapped_config(self.arm, "arm")
        if getattr(arm, "use_degrees", True) is False:
            raise ValueError("clipft_ee_arm needs joint positions in degrees: set --robot.arm.use_degrees=true")
        self.workspace.validate()
        if self.ik_tolerance <= 0:
            raise ValueError(f"ik_tolerance must be > 0 m, got {self.ik_tolerance}")


@RobotConfig.register_subclass("clipft_diff_drive")
@dataclass
class DiffDriveBaseConfig(RobotConfig):
    """Any LeRobot wheeled base with ``linear.vel`` / ``angular.vel`` actions (e.g. ``earthrover_mini_plus``),
    carrying the object ``object_offset`` m ahead of its axle, watched by a fixed camera.

    Commands are in m/s and rad/s, clamped to ``max_linear`` / ``max_angular``, and sent in the base's
    own units (``linear_unit``: m/s of one unit of its ``linear.vel``; the EarthRover takes -1..1).
    The pose (x, y of the object, heading theta) is dead reckoning of the commands sent, from
    ``start_pose``; for positions that do not drift use ``--position=marker`` (a fiducial on the object).
    Example: --robot.type=clipft_diff_drive --robot.base='{type: earthrover_mini_plus}'
    --robot.cameras='{front: {type: opencv, index_or_path: 0, width: 640, height: 480, fps: 30}}'
    """

    base: dict[str, Any] = field(default_factory=dict)
    """The LeRobot base's own config, ``type`` and its options: ``--robot.base='{type: earthrover_mini_plus}'``."""
    cameras: dict[str, CameraConfig] = field(default_factory=dict)
    """The fixed camera(s) the scorer sees (the paper's camera is not on the robot); empty: the base's own images."""
    linear_unit: float = 1.0
    """m/s of one unit of the base's ``linear.vel``."""
    angular_unit: float = 1.0
    """rad/s of one unit of the base's ``angular.vel``."""
    max_linear: float = 0.3
    """Speed clamp, m/s."""
    max_angular: float = 1.0
    """Turn-rate clamp, rad/s."""
    object_offset: float = 0.25
    """Distance (m) of the carried object ahead of the axle (the controller's axes need it > 0)."""
    start_pose: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Axle x, y (m) and heading (rad) at connect, in the table frame."""

    def validate(self) -> None:
        wrapped_config(self.base, "base")
        for name in ("linear_unit", "angular_unit", "max_linear", "max_angular", "object_offset"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if len(self.start_pose) != 3:
            raise ValueError(f"start_pose is x, y (m), heading (rad), got {self.start_pose}")
