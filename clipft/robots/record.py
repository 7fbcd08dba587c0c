"""``clipft record``: teleoperated episodes of a LeRobot robot into clipft's dataset schema.

The same thresholded (image, y) samples as ``clipft collect`` writes for simulation (paper
Algorithm 1; the paper collected 4,000 per robot by manual control): at every control step the
teleoperator's action goes to the robot (through its safety clamps), the object's position comes
from the robot itself or a fiducial marker, y = -||goal - object||, and the step is stored only
when |y[k] - y[k-1]| > threshold. Each episode is saved as it ends, so an interrupt keeps every
finished episode and ``--resume`` continues to the target. Between episodes a reset phase:
a simulated twin re-draws its scene; a real robot pauses ``reset_s`` for a person to reset it.

Teleoperators are LeRobot's (``--teleop.type=keyboard_rover`` for a base: its ``linear.vel`` /
``angular.vel`` match clipft's base), ``clipft_keyboard_xy`` for an arm (arrow keys or W/A/S/D in
metres; LeRobot 0.4.4's ``keyboard_ee`` drops arrow keys and sends unit steps), or
``clipft_scripted``: the collection behaviour policy of ``clipft collect`` (towards and away from
the goal, with noise and reversals) driving the robot from its own observations, for twins and
for rehearsing a real setup.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path

import lerobot.teleoperators.gamepad  # noqa: F401  (registers LeRobot's gamepad teleoperator)
import lerobot.teleoperators.keyboard  # noqa: F401  (keyboard, keyboard_ee, keyboard_rover)
import numpy as np
from lerobot.robots import RobotConfig
from lerobot.teleoperators import TeleoperatorConfig

import clipft.robots  # noqa: F401  (registers clipft's robot types)
from clipft.errors import ConfigError
from clipft.robots.config_robots import ClipftSimArmConfig
from clipft.robots.safety import SafeSession
from clipft.robots.teleop import ClipftScriptedConfig
from clipft.robots.world import ControlPeriod
from clipft.sim.rearrange import COMMAND_LIMITS, CONTROL_STEP_S, success_distance
from clipft.tasks import resolve_tasks


@dataclass
class RecordConfig:
    """Record teleoperated episodes into a clipft dataset (the schema of clipft collect).

    Example: clipft record --robot.type=clipft_sim_base --teleop.type=clipft_scripted
    --teleop.task=chair-rearrangement --task=chair-rearrangement --samples=4000
    """

    robot: RobotConfig = field(default_factory=ClipftSimArmConfig)
    teleop: TeleoperatorConfig = field(default_factory=ClipftScriptedConfig)
    task: str = "box-rearrangement"
    samples: int = 4000
    """Samples to store (the paper: 4,000 per robot)."""
    threshold: float = 0.001
    """delta_y (m): a step is stored only when |y[k] - y[k-1]| exceeds it."""
    episode_steps: int = 100
    """Control steps per episode."""
    reset_s: float = 10.0
    """Pause between episodes for resetting a real scene (a twin re-draws its own; 0 with --realtime=false)."""
    realtime: bool = True
    """Hold the task's control period (0.2 s, 1.0 s) per step."""
    image_size: int = 224
    """Stored image size (square; the camera image is resized)."""
    camera: str = "front"
    """The robot's observation key of the fixed camera."""
    goal: list[float] = field(default_factory=list)
    goal_file: str = ""
    position: str = "robot"
    calibration: str = ""
    marker_id: int = 0
    marker_height: float = 0.05
    seed: int = 0
    output: str = "outputs/datasets/robot"
    resume: bool = False

    def validate(self) -> None:
        tasks = resolve_tasks(self.task)
        if len(tasks) != 1 or tasks[0].simulator != "rearrange":
            raise ConfigError(f"--task {self.task!r}: record chair-rearrangement or box-rearrangement")
        for name in ("samples", "episode_steps", "image_size"):
            if getattr(self, name) < 1:
                raise ConfigError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(self, name)}")
        if self.threshold < 0 or self.reset_s < 0:
            raise ConfigError("--threshold and --reset-s must be >= 0")
        if self.position not in ("robot", "marker") or (self.position == "marker" and not self.calibration):
            raise ConfigError("--position is robot, or marker with --calibration (from `clipft calibrate`)")

    def task_root(self, task) -> Path:
        return Path(self.output) / task.name


def _resize(image: np.ndarray, size: int) -> np.ndarray:
    if image.shape[0] == size and image.shape[1] == size:
        return np.ascontiguousarray(image[..., :3])
    from PIL import Image

    return np.asarray(
        Image.fromarray(np.ascontiguousarray(image[..., :3])).resize((size, size), Image.Resampling.BICUBIC)
    )


def record(cfg: RecordConfig) -> dict:
    """Record until the dataset holds ``samples``; returns {samples, episodes, root, complete}."""
    from lerobot.robots.utils import make_robot_from_config
    from lerobot.teleoperators.utils import make_teleoperator_from_config
    from lerobot.utils.import_utils import register_third_party_plugins

    from clipft.collect.card import write_card
    from clipft.collect.dataset import DatasetMeta, create_dataset, open_dataset
    from clipft.collect.episodes import EpisodeWriter, quiet_libraries
    from clipft.collect.resume import repair_for_resume, stored_rollouts
    from clipft.interrupt import StopRequest
    from clipft.robots.run import marker_source, resolve_goal

    cfg.validate()
    register_third_party_plugins()
    quiet_libraries()
    task = resolve_tasks(cfg.task)[0]
    root = cfg.task_root(task)
    if root.exists() and not cfg.resume:
        raise ConfigError(f"{root} already holds a dataset; pass --resume to extend it, or choose another --output")
    if root.exists():
        repair_for_resume(root)  # what a kill -9 left of the newest episode, as clipft collect --resume does
    stored, used = stored_rollouts(root)
    markers = marker_source(cfg)
    robot = make_robot_from_config(cfg.robot)
    teleop = make_teleoperator_from_config(cfg.teleop)
    period = CONTROL_STEP_S[task.name] if cfg.realtime else 0.0
    episode = max(used) + 1 if used else 0
    with StopRequest() as stop, SafeSession(robot):
        teleop.connect()
        goal = resolve_goal(cfg, robot)
        created = not root.exists()
        dataset = create_dataset(root, task, cfg.image_size) if created else open_dataset(root, task)
        meta = DatasetMeta.read(root) if not created else DatasetMeta.for_task(task, cfg)
        meta.config = {**dataclasses.asdict(cfg), "robot": cfg.robot.type, "teleop": cfg.teleop.type}
        meta.samples_target = cfg.samples
        meta.write(root)
        writer = EpisodeWriter(dataset, lambda count: None)
        try:
            while stored < cfg.samples and not stop:
                if hasattr(robot, "reset_scene"):
                    robot.reset_scene(episode)
                elif episode > 0 and cfg.reset_s > 0:
                    print(f"reset the scene: episode {episode} starts in {cfg.reset_s:.0f} s")
                    time.sleep(cfg.reset_s)
                if hasattr(teleop, "new_episode"):
                    teleop.new_episode()
                frames = _record_episode(robot, teleop, task, cfg, goal, markers, episode, period, stop)
                frames = frames[: cfg.samples - stored]
                if stop:
                    break  # the episode in progress is dropped, as in clipft collect
                if frames:
                    writer.submit(frames)
                    stored += len(frames)
                episode += 1
        finally:
            try:
                writer.finish()
            finally:
                teleop.disconnect()
    stored, used = stored_rollouts(root)
    if stored == 0 and created:
        import shutil

        shutil.rmtree(root)  # stopped before the first episode ended: nothing to keep
    elif stored:
        write_card(root, DatasetMeta.read(root), stored, len(used))
    return {"samples": stored, "episodes": len(used), "root": root, "complete": stored >= cfg.samples}


def _record_episode(robot, teleop, task, cfg, goal, markers, episode, period, stop) -> list[dict]:
    from clipft.collect.dataset import sample_frame

    frames = []
    pacing = ControlPeriod(period)
    observation = robot.get_observation()

    def object_of(raw):
        if markers is not None:
            return markers.position(raw[cfg.camera], cfg.marker_id)
        return np.array([raw["x"], raw["y"], raw.get("z", 0.0)], dtype=np.float64)

    obj = object_of(observation)
    y_previous = float(np.float32(-np.linalg.norm(goal - obj)))
    limits = COMMAND_LIMITS[task.name]
    for step in range(1, cfg.episode_steps + 1):
        if stop:
            break
        teleop.send_feedback({"object": obj, "goal": goal, "heading": float(observation.get("theta", 0.0))})
        sent = robot.send_action(teleop.get_action())
        pacing.wait()
        observation = robot.get_observation()
        obj = object_of(observation)
        y = float(np.float32(-np.linalg.norm(goal - obj)))
        if abs(y - y_previous) > cfg.threshold:
            distance = success_distance(task.name, obj, goal)
            action = np.zeros(4, dtype=np.float32)
            action[:2] = np.asarray(list(sent.values())[:2], dtype=np.float64) / limits
            robot_position = np.array([observation["x"], observation["y"], observation.get("z", 0.0)])
            frames.append(
                sample_frame(
                    image=_resize(np.asarray(observation[cfg.camera]), cfg.image_size),
                    state=np.append(robot_position, 1.0),
                    action=action,
                    robot=robot_position,
                    obj=obj,
                    target=goal,
                    y=y,
                    y_previous=y_previous,
                    distance=distance,
                    success=distance <= task.success_distance,
                    metaworld_success=distance <= task.success_distance,
                    step=step,
                    episode=episode,
                    task=task.t1,
                )
            )
        y_previous = y
    return frames
