"""clipft's LeRobot robots: the simulated twins of the paper's two real robots, and a myCobot 280.

All follow LeRobot's ``Robot`` interface (connect / get_observation / send_action / disconnect,
``observation_features`` / ``action_features``), so LeRobot's tools and clipft's controller
drive them alike. Observations carry the robot's own position (forward kinematics or odometry:
the object is rigidly attached, the paper's assumption) and the camera image; actions are in
the robot's units (metres, m/s, rad/s) and pass the safety clamps before anything moves.
"""

from __future__ import annotations

import numpy as np
from lerobot.robots import Robot
from lerobot.utils.errors import DeviceAlreadyConnectedError, DeviceNotConnectedError

from clipft.robots.config_robots import ClipftSimArmConfig, ClipftSimBaseConfig, MyCobot280Config
from clipft.robots.safety import LostFrame, clamp_step, clamp_velocity

CAMERA_KEY = "front"
"""Name of the fixed camera in the twins' observations."""


class _SimTwin(Robot):
    """Shared part of the twins: one RearrangeScene, advanced one control step per action."""

    task_name: str

    def __init__(self, config):
        super().__init__(config)
        self.config = config
        self._scene = None
        self._observations = 0

    @property
    def is_connected(self) -> bool:
        return self._scene is not None

    @property
    def is_calibrated(self) -> bool:
        return True

    def calibrate(self) -> None:
        pass

    def configure(self) -> None:
        pass

    def _make_scene(self, **options):
        from clipft.sim.metaworld_scene import Variation
        from clipft.sim.rearrange import RearrangeScene
        from clipft.tasks import REARRANGE_TASKS

        scene = RearrangeScene(
            REARRANGE_TASKS[self.task_name],
            camera=self.config.camera,
            image_size=self.config.image_size,
            max_steps=2**62,  # a robot has no episode limit
            **options,
        )
        self._last = scene.reset(Variation.for_episode(self.config.seed, self.config.variation))
        return scene

    def connect(self, calibrate: bool = True) -> None:
        if self.is_connected:
            raise DeviceAlreadyConnectedError(f"{self} is already connected")
        self._scene = self._make_scene()
        self._observations = 0

    def disconnect(self) -> None:
        if not self.is_connected:
            raise DeviceNotConnectedError(f"{self} is not connected")
        self._scene.close()
        self._scene = None

    def _image(self) -> np.ndarray:
        self._observations += 1
        if self.config.lose_frame_at and self._observations >= self.config.lose_frame_at:
            raise LostFrame(f"{self}: no camera frame at observation {self._observations}")
        return self._scene.render()

    def _require_connection(self) -> None:
        if not self.is_connected:
            raise DeviceNotConnectedError(f"{self} is not connected")

    def reset_scene(self, variation: int) -> None:
        """The twin's reset phase between recorded episodes: the scene starts from another variation
        (a real robot's scene is reset by a person during ``clipft record``'s reset pause)."""
        from clipft.sim.metaworld_scene import Variation

        self._require_connection()
        self._last = self._scene.reset(Variation.for_episode(self.config.seed, variation))

    @property
    def scene(self):
        """The twin's scene (ground truth for tests and the simulated Goal oracle)."""
        return self._scene


class ClipftSimArm(_SimTwin):
    """Twin of the box-rearrangement arm: action ``delta_x``/``delta_y`` (m), observation x, y, z (m) + image."""

    config_class = ClipftSimArmConfig
    name = "clipft_sim_arm"
    task_name = "box-rearrangement"

    def connect(self, calibrate: bool = True) -> None:
        if self.is_connected:
            raise DeviceAlreadyConnectedError(f"{self} is already connected")
        self.config.workspace.validate()
        self._scene = self._make_scene(markers=self.config.markers)
        self._observations = 0

    @property
    def observation_features(self) -> dict:
        size = self.config.image_size
        return {"x": float, "y": float, "z": float, CAMERA_KEY: (size, size, 3)}

    @property
    def action_features(self) -> dict:
        return {"delta_x": float, "delta_y": float}

    def zero_action(self) -> dict:
        return {"delta_x": 0.0, "delta_y": 0.0}

    def get_observation(self) -> dict:
        self._require_connection()
        x, y, z = self._last.robot_position
        return {"x": float(x), "y": float(y), "z": float(z), CAMERA_KEY: self._image()}

    def send_action(self, action: dict) -> dict:
        self._require_connection()
        delta = clamp_step(self._last.robot_position, [action["delta_x"], action["delta_y"]], self.config.workspace)
        before = self._last.robot_position.copy()
        self._last, _ = self._scene.step(self._scene.controller_action(delta))
        moved = self._last.robot_position - before
        return {"delta_x": float(moved[0]), "delta_y": float(moved[1])}


class ClipftSimBase(_SimTwin):
    """Twin of the chair-rearrangement base: action ``linear.vel`` (m/s), ``angular.vel`` (rad/s) held for
    one 0.2 s control step; observation x, y (the chair's position, m), theta (rad) + image."""

    config_class = ClipftSimBaseConfig
    name = "clipft_sim_base"
    task_name = "chair-rearrangement"

    @property
    def observation_features(self) -> dict:
        size = self.config.image_size
        return {"x": float, "y": float, "theta": float, CAMERA_KEY: (size, size, 3)}

    @property
    def action_features(self) -> dict:
        return {"linear.vel": float, "angular.vel": float}

    def zero_action(self) -> dict:
        return {"linear.vel": 0.0, "angular.vel": 0.0}

    def get_observation(self) -> dict:
        self._require_connection()
        x, y, _ = self._last.robot_position
        theta = self._scene.heading
        return {"x": float(x), "y": float(y), "theta": theta, CAMERA_KEY: self._image()}

    def send_action(self, action: dict) -> dict:
        self._require_connection()
        linear, angular = clamp_velocity(
            action["linear.vel"], action["angular.vel"], self.config.max_linear, self.config.max_angular
        )
        self._last, _ = self._scene.step(self._scene.controller_action(np.array([linear, angular])))
        return {"linear.vel": linear, "angular.vel": angular}


class MyCobot280(Robot):
    """An Elephant Robotics myCobot 280 over ``pymycobot`` (``get_coords``, ``sync_send_coords``).

    Coordinates are the arm's own (mm, degrees, base frame); clipft's actions and observations are
    in metres. Each ``send_action`` is one blocking move of the end effector by (delta_x, delta_y),
    clamped to the configured workspace and step, at the configured height and orientation.
    """

    config_class = MyCobot280Config
    name = "mycobot_280"

    def __init__(self, config: MyCobot280Config):
        super().__init__(config)
        self.config = config
        self._arm = None
        self.cameras = {}

    @property
    def observation_features(self) -> dict:
        cameras = {key: (camera.height, camera.width, 3) for key, camera in self.config.cameras.items()}
        return {"x": float, "y": float, "z": float, **cameras}

    @property
    def action_features(self) -> dict:
        return {"delta_x": float, "delta_y": float}

    @property
    def is_connected(self) -> bool:
        return self._arm is not None

    @property
    def is_calibrated(self) -> bool:
        return True  # the arm keeps its own joint calibration

    def calibrate(self) -> None:
        pass

    def configure(self) -> None:
        pass

    def zero_action(self) -> dict:
        return {"delta_x": 0.0, "delta_y": 0.0}

    def connect(self, calibrate: bool = True) -> None:
        if self.is_connected:
            raise DeviceAlreadyConnectedError(f"{self} is already connected")
        self.config.workspace.validate()
        try:
            from pymycobot import MyCobot280 as Driver
        except ImportError as error:
            raise ImportError("the myCobot 280 needs pymycobot: pip install pymycobot") from error
        from lerobot.cameras.utils import make_cameras_from_configs

        self._arm = Driver(self.config.port, self.config.baudrate)
        if not self._coords():
            self._arm = None
            raise DeviceNotConnectedError(f"myCobot 280 on {self.config.port} returned no coordinates")
        self.cameras = make_cameras_from_configs(self.config.cameras)
        for camera in self.cameras.values():
            camera.connect()

    def _coords(self) -> list[float]:
        coords = self._arm.get_coords()
        if not isinstance(coords, list | tuple) or len(coords) != 6:
            return []
        return [float(value) for value in coords]

    def _position(self) -> np.ndarray:
        coords = self._coords()
        if not coords:
            raise DeviceNotConnectedError("myCobot 280: get_coords returned no coordinates")
        return np.array(coords[:3]) / 1000.0

    def get_observation(self) -> dict:
        if not self.is_connected:
            raise DeviceNotConnectedError(f"{self} is not connected")
        x, y, z = self._position()
        observation = {"x": float(x), "y": float(y), "z": float(z)}
        for key, camera in self.cameras.items():
            frame = camera.async_read() if hasattr(camera, "async_read") else camera.read()
            if frame is None:
                raise LostFrame(f"camera {key} returned no frame")
            observation[key] = frame
        return observation

    def send_action(self, action: dict) -> dict:
        if not self.is_connected:
            raise DeviceNotConnectedError(f"{self} is not connected")
        position = self._position()
        delta = clamp_step(position, [action["delta_x"], action["delta_y"]], self.config.workspace)
        if np.any(np.abs(delta) > 1e-6):
            target_mm = [
                (position[0] + delta[0]) * 1000.0,
                (position[1] + delta[1]) * 1000.0,
                self.config.height_mm,
                *self.config.orientation_deg,
            ]
            self._arm.sync_send_coords(target_mm, self.config.speed, 1, self.config.move_timeout_s)
        return {"delta_x": float(delta[0]), "delta_y": float(delta[1])}

    def disconnect(self) -> None:
        if not self.is_connected:
            raise DeviceNotConnectedError(f"{self} is not connected")
        try:
            self._arm.stop()
        finally:
            for camera in self.cameras.values():
                if camera.is_connected:
                    camera.disconnect()
            self._arm = None
