"""Robots beyond MetaWorld: LeRobot ``Robot`` classes (simulated twins and real robots), safety
clamps, and object positions from fiducial markers.

Importing this package registers clipft's robot types with LeRobot (``clipft_sim_arm``,
``clipft_sim_base``, ``mycobot_280``, and the adapters of LeRobot's own robots ``clipft_ee_arm`` and
``clipft_diff_drive``) and the ``clipft_scripted`` and ``clipft_keyboard_xy`` teleoperators; the ``lerobot_robot_clipft`` plugin distribution does it
for LeRobot's own tools (``lerobot-record --robot.type=mycobot_280 ...``).
"""

from clipft.robots.adapters import DiffDriveBase, EndEffectorArm
from clipft.robots.config_robots import (
    ClipftSimArmConfig,
    ClipftSimBaseConfig,
    DiffDriveBaseConfig,
    EndEffectorArmConfig,
    MyCobot280Config,
)
from clipft.robots.robots import ClipftSimArm, ClipftSimBase, MyCobot280
from clipft.robots.teleop import ClipftKeyboardXY, ClipftKeyboardXYConfig, ClipftScripted, ClipftScriptedConfig

__all__ = [
    "ClipftSimArm",
    "ClipftSimArmConfig",
    "ClipftSimBase",
    "ClipftSimBaseConfig",
    "ClipftKeyboardXY",
    "ClipftKeyboardXYConfig",
    "ClipftScripted",
    "ClipftScriptedConfig",
    "DiffDriveBase",
    "DiffDriveBaseConfig",
    "EndEffectorArm",
    "EndEffectorArmConfig",
    "MyCobot280",
    "MyCobot280Config",
]
