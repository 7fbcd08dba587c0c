"""LeRobot plugin entry point: importing it registers clipft's robot types with LeRobot.

``lerobot-record --robot.type=mycobot_280 ...`` or ``make_robot_from_config`` then find them;
the implementations live in :mod:`clipft.robots`.
"""

from clipft.robots import (  # noqa: F401  (registration happens on import)
    ClipftSimArm,
    ClipftSimArmConfig,
    ClipftSimBase,
    ClipftSimBaseConfig,
    DiffDriveBase,
    DiffDriveBaseConfig,
    EndEffectorArm,
    EndEffectorArmConfig,
    MyCobot280,
    MyCobot280Config,
)
