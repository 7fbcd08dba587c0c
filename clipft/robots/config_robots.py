"""LeRobot configs of clipft's robots (registered on import: ``--robot.type=clipft_sim_arm`` ...)."""

from __future__ import annotations

from dataclasses import dataclass, field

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
