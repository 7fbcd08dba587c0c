"""``clipft run``: one closed-loop trial of the bundled controller on a LeRobot robot, in real time.

The robot is any LeRobot robot type (``--robot.type=mycobot_280``, or a simulated twin:
``clipft_sim_arm``, ``clipft_sim_base``); the scorer is a column of ``clipft eval`` (goal, none,
or an open_clip model). The trial is written to OUTPUT/trial.json (distance per step, success)
with a distance plot, like an evaluation's example trial.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from lerobot.robots import RobotConfig

import clipft.robots  # noqa: F401  (registers clipft's robot types)
from clipft.control.controller import ControllerConfig
from clipft.errors import ConfigError
from clipft.robots.config_robots import ClipftSimArmConfig
from clipft.scorers import ScorerConfig, build_scorer, column_controller, load_scorer_models
from clipft.sim.rearrange import CONTROL_STEP_S
from clipft.tasks import resolve_tasks


@dataclass
class RunConfig:
    """One real-time trial of the randomized controller on a robot.

    Example: clipft run --robot.type=clipft_sim_arm --task=box-rearrangement --scorer.kind=goal
    """

    robot: RobotConfig = field(default_factory=ClipftSimArmConfig)
    """The LeRobot robot (--robot.type=clipft_sim_arm | clipft_sim_base | mycobot_280 | any plugin's)."""
    task: str = "box-rearrangement"
    """A task of the table whose texts, success rule and gains apply (chair- or box-rearrangement)."""
    scorer: ScorerConfig = field(default_factory=lambda: ScorerConfig(name="Goal", kind="goal"))
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    """The controller; fields left at their defaults take the task's own gains (as clipft eval)."""
    steps: int = 0
    """Control steps (0: the task's)."""
    seed: int = 0
    realtime: bool = True
    """Hold the task's control period (0.2 s, 1.0 s) per step; false runs a simulated twin at full speed."""
    goal: list[float] = field(default_factory=list)
    """The object's goal x, y, z (m). Empty: the twin's own, or goal_file."""
    goal_file: str = ""
    """A goal written by `clipft goal` (JSON with a 'position')."""
    position: str = "robot"
    """Where the object's position comes from: robot (it is rigidly attached) or marker (fiducial)."""
    calibration: str = ""
    """For position marker: the table calibration written by `clipft calibrate`."""
    marker_id: int = 0
    marker_height: float = 0.05
    """Height (m) of the object's marker above the table."""
    marker_heading: float | None = None
    """For a base with position marker: its heading is the marker's top-edge direction plus this
    (rad) instead of its own dead-reckoned theta (0 when the marker's top edge points forward)."""
    camera_key: str = "front"
    """The observation key of the fixed camera the scorer sees."""
    output: str = "outputs/runs/robot-trial"

    def validate(self) -> None:
        tasks = resolve_tasks(self.task)
        if len(tasks) != 1:
            raise ConfigError(f"--task names one task, got {self.task!r}")
        if tasks[0].simulator != "rearrange":
            raise ConfigError(
                f"--task {self.task!r}: clipft run drives robots on chair-rearrangement or box-rearrangement"
            )
        if self.scorer.kind == "ppo":
            raise ConfigError("--scorer.kind ppo acts in MetaWorld only; use goal, none or clip")
        if self.scorer.perturbation is not None:
            raise ConfigError(
                "--scorer.perturbation is for clipft eval's simulated trials; a robot's camera is its own"
            )
        self.scorer.validate()
        if self.position not in ("robot", "marker"):
            raise ConfigError(f"--position must be robot or marker, got {self.position!r}")
        if self.marker_heading is not None and self.position != "marker":
            raise ConfigError("--marker-heading needs --position marker (the heading is read from the object's marker)")
        if self.position == "marker" and not self.calibration:
            raise ConfigError("--position marker needs --calibration (the file `clipft calibrate` wrote)")
        if self.goal and len(self.goal) != 3:
            raise ConfigError(f"--goal is x, y, z in metres, got {self.goal}")
        if self.steps < 0:
            raise ConfigError(f"--steps must be >= 0, got {self.steps}")
        self.controller.validate()


def resolve_goal(cfg, robot) -> np.ndarray:
    """The goal of a RunConfig or RecordConfig (``goal``, ``goal_file``): given, from a goal file,
    or (simulated twins) the scene's own."""
    if cfg.goal:
        return np.asarray(cfg.goal, dtype=np.float64)
    if cfg.goal_file:
        path = Path(cfg.goal_file)
        if not path.is_file():
            raise ConfigError(f"--goal-file {path} does not exist; capture one with `clipft goal`")
        return np.asarray(json.loads(path.read_text())["position"], dtype=np.float64)
    scene = getattr(robot, "scene", None)
    if scene is None:
        raise ConfigError("a real robot needs its goal: --goal x,y,z or --goal-file (see `clipft goal`)")
    return scene.goal


def marker_source(cfg):
    """For ``position: marker`` in a RunConfig or RecordConfig, the object's marker positions from the
    table calibration; None when the robot's own position is the object's."""
    if cfg.position != "marker":
        return None
    from clipft.robots.fiducial import MarkerPositionSource, TableFrame

    return MarkerPositionSource(TableFrame.load(cfg.calibration), {cfg.marker_id: cfg.marker_height})


def run_robot(cfg: RunConfig) -> dict:
    """Connect, run one trial, stop and disconnect (whatever happens); returns the trial record."""
    from lerobot.robots.utils import make_robot_from_config
    from lerobot.utils.import_utils import register_third_party_plugins

    from clipft.control.closed_loop import run_trials
    from clipft.robots.safety import SafeSession
    from clipft.robots.world import PositionSource, RobotWorld

    cfg.validate()
    register_third_party_plugins()
    task = resolve_tasks(cfg.task)[0]
    steps = cfg.steps or task.episode_steps
    controller = column_controller(cfg.controller, cfg.scorer, task)
    scorer = build_scorer(cfg.scorer, task, load_scorer_models([cfg.scorer]))
    markers = marker_source(cfg)
    position = (
        PositionSource()
        if markers is None
        else PositionSource("marker", cfg.marker_id, markers, heading_offset=cfg.marker_heading)
    )
    robot = make_robot_from_config(cfg.robot)
    output = Path(cfg.output)
    output.mkdir(parents=True, exist_ok=True)
    with SafeSession(robot):
        world = RobotWorld(
            robot,
            task.name,
            resolve_goal(cfg, robot),
            position,
            period_s=CONTROL_STEP_S[task.name] if cfg.realtime else 0.0,
            camera_key=cfg.camera_key,
        )
        rng = [np.random.default_rng([cfg.seed, 0])]
        records = run_trials(world, scorer, [None], steps, task.success_distance, controller, rng)
    distance = records.distance[0]
    reached = np.nonzero(distance <= task.success_distance)[0]
    record = {
        "task": task.name,
        "robot": cfg.robot.type,
        "scorer": cfg.scorer.name,
        "steps": steps,
        "success_any": bool(records.success_any[0]),
        "success_final": bool(records.success_final[0]),
        "first_success_step": int(reached[0]) if len(reached) else None,
        "initial_distance": float(distance[0]),
        "final_distance": float(distance[-1]),
        "distance": [float(value) for value in distance],
    }
    partial = output / "trial.json.partial"
    partial.write_text(json.dumps(record, indent=2) + "\n")
    partial.replace(output / "trial.json")
    _plot(output / "distance.png", distance, task)
    return record


def _plot(path: Path, distance: np.ndarray, task) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(6, 3.5))
    axis.plot(np.arange(len(distance)), distance, label="distance to goal")
    axis.axhline(task.success_distance, color="grey", linestyle="--", label="success tolerance")
    axis.set_xlabel("control step")
    axis.set_ylabel("m")
    axis.set_title(task.name)
    axis.legend()
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
