"""clipft's LeRobot robots through their simulated twins (no hardware): plugin discovery, the
Robot interface, safety clamps and stops, real-time pacing, and closed-loop control."""

import dataclasses
import sys
import types

import numpy as np
import pytest

from clipft.control.closed_loop import GoalScorer, run_trials
from clipft.control.controller import ControllerConfig
from clipft.robots import ClipftSimArm, ClipftSimArmConfig, ClipftSimBase, ClipftSimBaseConfig
from clipft.robots.safety import LostFrame, SafeSession, Workspace, clamp_step, clamp_velocity
from clipft.robots.world import PositionSource, RobotWorld
from clipft.tasks import REARRANGE_TASKS

pytestmark = pytest.mark.metaworld  # the twins render with MuJoCo


def test_lerobot_finds_the_plugin_and_builds_every_robot_type(tmp_path):
    from lerobot.robots import RobotConfig
    from lerobot.robots.utils import make_robot_from_config
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()  # imports the installed lerobot_robot_clipft distribution
    built = {}
    for name in ("clipft_sim_arm", "clipft_sim_base", "mycobot_280"):
        config = RobotConfig.get_choice_class(name)(calibration_dir=tmp_path)
        built[name] = type(make_robot_from_config(config)).__name__
    assert built == {"clipft_sim_arm": "ClipftSimArm", "clipft_sim_base": "ClipftSimBase", "mycobot_280": "MyCobot280"}


def test_clamps():
    workspace = Workspace(x=(0.0, 0.2), y=(0.1, 0.3), max_step=0.05)
    np.testing.assert_allclose(clamp_step([0.1, 0.2], [0.2, -0.01], workspace), [0.05, -0.01])
    np.testing.assert_allclose(clamp_step([0.18, 0.12], [0.04, -0.04], workspace), [0.02, -0.02])  # edges
    assert clamp_velocity(2.0, -3.0, 0.5, 1.0) == (0.5, -1.0)
    with pytest.raises(ValueError, match="low < high"):
        Workspace(x=(0.2, 0.1)).validate()


def test_sim_arm_speaks_lerobots_robot_interface(tmp_path):
    from lerobot.utils.errors import DeviceNotConnectedError

    robot = ClipftSimArm(ClipftSimArmConfig(calibration_dir=tmp_path, image_size=64))
    with pytest.raises(DeviceNotConnectedError):
        robot.get_observation()
    robot.connect()
    try:
        observation = robot.get_observation()
        assert set(observation) == set(robot.observation_features)
        assert observation["front"].shape == robot.observation_features["front"]
        sent = robot.send_action({"delta_x": 0.3, "delta_y": 0.0})  # clamped to the 0.05 m step
        assert sent["delta_x"] == pytest.approx(min(0.05, 0.22 - observation["x"]))
        after = robot.get_observation()
        assert after["x"] - observation["x"] == pytest.approx(sent["delta_x"])
    finally:
        robot.disconnect()
    assert not robot.is_connected


class _Recorder(ClipftSimBase):
    def __init__(self, config):
        super().__init__(config)
        self.sent = []

    def send_action(self, action):
        self.sent.append(dict(action))
        return super().send_action(action)


def test_a_lost_frame_or_an_error_stops_the_robot_with_a_zero_command_and_disconnects(tmp_path):
    task = REARRANGE_TASKS["chair-rearrangement"]
    robot = _Recorder(ClipftSimBaseConfig(calibration_dir=tmp_path, image_size=32, lose_frame_at=4))
    config = dataclasses.replace(ControllerConfig(), **task.controller_overrides())
    with pytest.raises(LostFrame, match="observation 4"), SafeSession(robot):
        world = RobotWorld(robot, task.name, np.zeros(3))
        run_trials(world, GoalScorer(scalar=True), [None], 50, 0.0, config, [np.random.default_rng(0)])
    assert robot.sent[-1] == {"linear.vel": 0.0, "angular.vel": 0.0} and len(robot.sent) == 4
    assert not robot.is_connected
    robot = _Recorder(ClipftSimBaseConfig(calibration_dir=tmp_path, image_size=32))
    with pytest.raises(KeyboardInterrupt), SafeSession(robot):
        robot.send_action({"linear.vel": 0.3, "angular.vel": 0.1})
        raise KeyboardInterrupt
    assert robot.sent[-1] == robot.zero_action() and not robot.is_connected


@pytest.mark.parametrize(
    "robot_class, config_class, name",
    [
        (ClipftSimArm, ClipftSimArmConfig, "box-rearrangement"),
        (ClipftSimBase, ClipftSimBaseConfig, "chair-rearrangement"),
    ],
)
def test_goal_oracle_drives_each_twin_to_success_through_the_robot_interface(tmp_path, robot_class, config_class, name):
    task = REARRANGE_TASKS[name]
    robot = robot_class(config_class(calibration_dir=tmp_path, image_size=32, variation=2))
    config = dataclasses.replace(ControllerConfig(), **task.controller_overrides())
    with SafeSession(robot):
        world = RobotWorld(robot, name, robot.scene.goal)
        records = run_trials(
            world, GoalScorer(scalar=task.goal_signal == "scalar"), [None], task.episode_steps,
            task.success_distance, config, [np.random.default_rng(0)],
        )  # fmt: skip
    assert records.success_any.all()
    assert records.distance[0, -1] < records.distance[0, 0]


def test_object_position_from_markers_in_the_robots_own_camera_image(tmp_path):
    from clipft.robots import fiducial
    from clipft.sim.rearrange import BOX_HALF, MARKER_BLACK, MARKER_TILE, RED_MARKER, REFERENCE_MARKERS

    robot = ClipftSimArm(ClipftSimArmConfig(calibration_dir=tmp_path, image_size=640, markers=True))
    with SafeSession(robot):
        fovy = float(robot.scene.model.cam("corner4").fovy[0])
        references = [
            fiducial.ReferenceMarker(i, x, y, MARKER_TILE * MARKER_BLACK) for i, (x, y) in REFERENCE_MARKERS.items()
        ]
        frame = fiducial.calibrate(
            robot.get_observation()["front"], fiducial.CameraIntrinsics.from_fovy(fovy, 640, 640), references
        )
        source = fiducial.MarkerPositionSource(frame, {RED_MARKER: 2 * BOX_HALF})
        world = RobotWorld(robot, "box-rearrangement", robot.scene.goal, PositionSource("marker", RED_MARKER, source))
        observation = world.reset()
        truth = robot.scene._state.position
        assert np.linalg.norm(observation.object[0, :2] - truth[:2]) < 0.005
        world.act(np.array([0.02, 0.02, 0.0]))
        observation = world.observe()
        assert np.linalg.norm(observation.object[0, :2] - robot.scene._state.position[:2]) < 0.005


def test_real_time_pacing_waits_out_the_control_period(tmp_path):
    now = [100.0]
    waits = []

    def sleep(seconds):
        waits.append(seconds)
        now[0] += seconds

    robot = ClipftSimArm(ClipftSimArmConfig(calibration_dir=tmp_path, image_size=32))
    with SafeSession(robot):
        world = RobotWorld(robot, "box-rearrangement", np.zeros(3), period_s=1.0, clock=lambda: now[0], sleep=sleep)
        world.reset()
        now[0] += 0.3  # scoring took 0.3 s
        world.act(np.zeros(3))
        now[0] += 1.4  # an overrun: no wait, the next deadline moves on
        world.act(np.zeros(3))
    assert waits == [pytest.approx(0.7)]


def test_mycobot_280_moves_in_millimetres_within_its_workspace_and_stops_on_disconnect(tmp_path, monkeypatch):
    from clipft.robots import MyCobot280, MyCobot280Config

    calls = []

    class FakeDriver:
        def __init__(self, port, baudrate):
            calls.append(("open", port, baudrate))
            self.coords = [150.0, 0.0, 120.0, -180.0, 0.0, 0.0]

        def get_coords(self):
            return list(self.coords)

        def sync_send_coords(self, coords, speed, mode, timeout):
            calls.append(("move", [round(value, 6) for value in coords], speed, mode))
            self.coords = list(coords)

        def stop(self):
            calls.append(("stop",))

    monkeypatch.setitem(sys.modules, "pymycobot", types.SimpleNamespace(MyCobot280=FakeDriver))
    robot = MyCobot280(MyCobot280Config(calibration_dir=tmp_path, port="/dev/fake"))
    robot.connect()
    assert robot.get_observation() == {"x": 0.15, "y": 0.0, "z": 0.12}
    sent = robot.send_action({"delta_x": 0.2, "delta_y": -0.01})  # 0.2 m: clamped to the 0.03 m step
    assert sent == {"delta_x": pytest.approx(0.03), "delta_y": pytest.approx(-0.01)}
    assert calls[-1] == ("move", [180.0, -10.0, 120.0, -180.0, 0.0, 0.0], 30, 1)
    robot.send_action({"delta_x": 0.03, "delta_y": 0.0})  # 0.21 m
    robot.send_action({"delta_x": 0.03, "delta_y": 0.0})  # 0.24 m
    sent = robot.send_action({"delta_x": 0.03, "delta_y": 0.0})  # would leave the workspace (x <= 0.26 m)
    assert calls[-1][1][0] == pytest.approx(260.0) and sent["delta_x"] == pytest.approx(0.02)
    robot.disconnect()
    assert calls[-1] == ("stop",) and not robot.is_connected


def test_clipft_run_drives_a_twin_and_writes_the_trial(tmp_path, capsys):
    import json

    from clipft.cli import main

    output = tmp_path / "trial"
    argv = ["run", "--robot.type=clipft_sim_base", f"--robot.calibration_dir={tmp_path}", "--robot.image_size=32"]
    assert main([*argv, "--task=chair-rearrangement", "--realtime=false", f"--output={output}"]) == 0
    record = json.loads((output / "trial.json").read_text())
    assert record["success_any"] and record["robot"] == "clipft_sim_base" and len(record["distance"]) == 201
    assert (output / "distance.png").is_file()
    assert "chair-rearrangement on clipft_sim_base with Goal: success" in capsys.readouterr().out
    # a CLIP column from the command line: an untrained tiny model
    clip = ["--scorer.name=tiny", "--scorer.kind=clip", "--scorer.model.architecture=clipft-tiny-p16-112"]
    assert main([*argv, *clip, "--task=chair-rearrangement", "--steps=3", f"--output={output}-tiny"]) == 0
    assert len(json.loads((tmp_path / "trial-tiny" / "trial.json").read_text())["distance"]) == 4
    assert "chair-rearrangement on clipft_sim_base with tiny:" in capsys.readouterr().out
    for bad, message in [
        (["--task=drawer-open"], "chair-rearrangement or box-rearrangement"),
        (["--task=box-rearrangement", "--position=marker"], "needs --calibration"),
        (["--task=box-rearrangement", "--scorer.kind=ppo"], "MetaWorld only"),
        (["--task=box-rearrangement", "--goal=[0.1, 0.2]"], "x, y, z"),
        (["--task=chair-rearrangement", "--marker-heading=0.0"], "needs --position marker"),
    ]:
        assert main([*argv, *bad, f"--output={tmp_path / 'bad'}"]) == 2
        assert message in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()


def test_calibrate_goal_and_run_with_marker_positions_on_the_marked_twin(tmp_path, capsys):
    import json

    from clipft.cli import main

    table, goal = tmp_path / "table.json", tmp_path / "goal.json"
    assert main(["calibrate", "--sim", "--output", str(table)]) == 0
    assert main(["goal", "--sim", "--calibration", str(table), "--output", str(goal)]) == 0
    assert "mm away" in capsys.readouterr().out
    argv = ["run", "--robot.type=clipft_sim_arm", f"--robot.calibration_dir={tmp_path}", "--robot.markers=true"]
    argv += ["--robot.image_size=640", "--task=box-rearrangement", "--position=marker", f"--calibration={table}"]
    argv += [f"--goal-file={goal}", "--realtime=false", f"--output={tmp_path / 'trial'}", "--steps=20"]
    assert main(argv) == 0
    assert json.loads((tmp_path / "trial" / "trial.json").read_text())["success_any"]
    assert main(["goal", "--calibration", str(tmp_path / "none.json"), "--sim"]) == 2
    assert "run `clipft calibrate` first" in capsys.readouterr().err
    assert main(["calibrate", "--image", str(tmp_path / "missing.png"), "--references", "x.yaml"]) == 2


def test_record_teleoperated_episodes_into_the_collect_schema_that_plain_lerobot_reloads(tmp_path, capsys):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from clipft.cli import main
    from clipft.collect.dataset import DatasetMeta
    from clipft.collect.samples import load_samples

    output = tmp_path / "data"
    argv = ["record", "--robot.type=clipft_sim_arm", f"--robot.calibration_dir={tmp_path}", "--robot.image_size=64"]
    argv += ["--teleop.type=clipft_scripted", "--task=box-rearrangement", "--realtime=false", "--image-size=32"]
    argv += ["--episode-steps=30", f"--output={output}"]
    assert main([*argv, "--samples=40"]) == 0
    root = output / "box-rearrangement"
    assert main([*argv, "--samples=40"]) == 2  # an existing dataset needs --resume
    assert "pass --resume" in capsys.readouterr().err
    assert main([*argv, "--samples=70", "--resume"]) == 0  # the next episodes, after the stored ones
    samples = load_samples(root, ["y", "y_previous", "rollout_episode"])
    assert len(samples["y"]) == 70
    assert (np.abs(samples["y"] - samples["y_previous"]) > 0.001).all()  # the thresholding rule
    episodes = np.unique(samples["rollout_episode"])
    assert len(episodes) >= 3 and list(episodes) == list(range(len(episodes)))
    meta = DatasetMeta.read(root)
    assert (meta.t1, meta.config["robot"], meta.config["teleop"]) == (
        "place a red box next to the yellow box",
        "clipft_sim_arm",
        "clipft_scripted",
    )
    dataset = LeRobotDataset("clipft/sim-box-rearrangement", root=root)
    assert dataset.num_frames == 70 and tuple(dataset[0]["observation.image"].shape) == (3, 32, 32)
    # `clipft collect` with robot/teleop flags is the same command
    argv[0] = "collect"
    assert main([*argv, "--samples=80", "--resume"]) == 0
    assert len(load_samples(root, ["y"])["y"]) == 80


def test_record_resume_repairs_what_a_kill_left_of_the_newest_episode(tmp_path):
    import os

    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from clipft.cli import main
    from clipft.collect.samples import load_samples

    output = tmp_path / "data"
    argv = ["record", "--robot.type=clipft_sim_arm", f"--robot.calibration_dir={tmp_path}", "--robot.image_size=64"]
    argv += ["--teleop.type=clipft_scripted", "--task=box-rearrangement", "--realtime=false", "--image-size=32"]
    argv += ["--episode-steps=30", f"--output={output}"]
    assert main([*argv, "--samples=40"]) == 0
    root = output / "box-rearrangement"
    kept = load_samples(root, ["rollout_episode"])["rollout_episode"]
    newest = sorted(root.glob("data/chunk-*/file-*.parquet"))[-1]
    os.truncate(newest, newest.stat().st_size // 2)  # a kill -9 while the newest episode was written
    assert main([*argv, "--samples=40", "--resume"]) == 0
    samples = load_samples(root, ["rollout_episode"])["rollout_episode"]
    assert len(samples) == 40 and len(set(kept.tolist())) >= 2
    assert LeRobotDataset("clipft/sim-box-rearrangement", root=root).num_frames == 40


def test_record_and_run_accept_lerobots_teleoperators_and_cameras_as_flags():
    from clipft.cli import _parse_config
    from clipft.robots.record import RecordConfig

    camera = "--robot.cameras={front: {type: opencv, index_or_path: 0, width: 640, height: 480, fps: 30}}"
    config = _parse_config(RecordConfig, ["--robot.type=mycobot_280", camera, "--teleop.type=keyboard_ee"])
    assert (config.robot.type, config.teleop.type, config.robot.cameras["front"].width) == (
        "mycobot_280",
        "keyboard_ee",
        640,
    )
    rover = _parse_config(RecordConfig, ["--robot.type=clipft_sim_base", "--teleop.type=keyboard_rover"])
    assert (rover.robot.type, rover.teleop.type) == ("clipft_sim_base", "keyboard_rover")
