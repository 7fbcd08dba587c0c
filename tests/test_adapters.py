"""The adapters of LeRobot's own robots (``clipft_ee_arm``, ``clipft_diff_drive``) on fake robots:
built from configs, end-effector moves through kinematics, dead reckoning, clamps, stops, and the
bundled controller driving each to its goal through RobotWorld (no hardware, no MuJoCo)."""

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
import pytest
from lerobot.robots import Robot, RobotConfig

from clipft.control.closed_loop import GoalScorer, run_trials
from clipft.control.controller import ControllerConfig
from clipft.robots import DiffDriveBase, DiffDriveBaseConfig, EndEffectorArm, EndEffectorArmConfig
from clipft.robots.safety import LostFrame, SafeSession, Workspace
from clipft.robots.world import RobotWorld
from clipft.sim.rearrange import integrate_unicycle
from clipft.tasks import REARRANGE_TASKS

UPPER, FORE = 0.20, 0.15
"""Link lengths (m) of the fake planar arm."""


@dataclass
class FakeJointArmConfig(RobotConfig):
    lose_frame_at: int = 0
    cameras: dict = field(default_factory=dict)


@dataclass
class FakeWheelsConfig(RobotConfig):
    pass


for _name, _class in (("clipft_test_joint_arm", FakeJointArmConfig), ("clipft_test_wheels", FakeWheelsConfig)):
    if _name not in RobotConfig.get_known_choices():
        RobotConfig.register_subclass(_name)(_class)


class FakeJointArm(Robot):
    """A position-controlled arm in LeRobot's terms: ``<motor>.pos`` in degrees, a 'front' camera."""

    config_class = FakeJointArmConfig
    name = "clipft_test_joint_arm"

    def __init__(self, config=None):
        self.config = config or FakeJointArmConfig()
        super().__init__(self.config)
        self.joints = {"shoulder_pan.pos": 30.0, "elbow_flex.pos": 60.0, "gripper.pos": 12.0}
        self.connected = False
        self.sent = []
        self.observations = 0

    observation_features = property(lambda self: {**dict.fromkeys(self.joints, float), "front": (4, 4, 3)})
    action_features = property(lambda self: dict.fromkeys(self.joints, float))
    is_connected = property(lambda self: self.connected)
    is_calibrated = property(lambda self: True)

    def connect(self, calibrate=True):
        self.connected = True

    def calibrate(self):
        pass

    def configure(self):
        pass

    def get_observation(self):
        self.observations += 1
        lost = self.config.lose_frame_at and self.observations >= self.config.lose_frame_at
        return {**self.joints, "front": None if lost else np.zeros((4, 4, 3), dtype=np.uint8)}

    def send_action(self, action):
        self.sent.append(dict(action))
        self.joints.update(action)
        return action

    def disconnect(self):
        self.connected = False


class PlanarKinematics:
    """Two-link planar arm at a fixed height, with LeRobot's ``RobotKinematics`` interface (degrees)."""

    def forward_kinematics(self, joints_deg):
        a, b = np.deg2rad(joints_deg[:2])
        pose = np.eye(4)
        pose[:3, 3] = [UPPER * math.cos(a) + FORE * math.cos(a + b), UPPER * math.sin(a) + FORE * math.sin(a + b), 0.1]
        pose[:2, :2] = [[math.cos(a + b), -math.sin(a + b)], [math.sin(a + b), math.cos(a + b)]]
        return pose

    def inverse_kinematics(self, current_deg, pose):
        x, y = pose[0, 3], pose[1, 3]
        cosine = (x * x + y * y - UPPER**2 - FORE**2) / (2 * UPPER * FORE)
        if abs(cosine) > 1:  # out of reach: the solver's best effort leaves the joints
            return np.asarray(current_deg, dtype=float)
        b = math.acos(cosine)
        a = math.atan2(y, x) - math.atan2(FORE * math.sin(b), UPPER + FORE * math.cos(b))
        return np.rad2deg([a, b])


class FakeWheels(Robot):
    config_class = FakeWheelsConfig
    name = "clipft_test_wheels"

    def __init__(self, config=None):
        super().__init__(config or FakeWheelsConfig())
        self.connected = False
        self.sent = []

    observation_features = property(lambda self: {"front": (4, 4, 3)})
    action_features = property(lambda self: {"linear.vel": float, "angular.vel": float})
    is_connected = property(lambda self: self.connected)
    is_calibrated = property(lambda self: True)

    def connect(self, calibrate=True):
        self.connected = True

    def calibrate(self):
        pass

    def configure(self):
        pass

    def get_observation(self):
        return {"front": np.zeros((4, 4, 3), dtype=np.uint8)}

    def send_action(self, action):
        self.sent.append(dict(action))
        return action

    def disconnect(self):
        self.connected = False


def _arm(tmp_path, arm=None, **options):
    config = EndEffectorArmConfig(
        calibration_dir=tmp_path,
        arm={"type": "clipft_test_joint_arm"},
        workspace=Workspace(x=(0.05, 0.40), y=(0.0, 0.30), max_step=0.03),
        **options,
    )
    return EndEffectorArm(config, robot=arm or FakeJointArm(), kinematics=PlanarKinematics())


def test_lerobot_builds_both_adapters_and_the_robots_they_wrap(tmp_path):
    from lerobot.robots.utils import make_robot_from_config

    import clipft.robots.adapters as adapters

    arm = make_robot_from_config(EndEffectorArmConfig(calibration_dir=tmp_path, arm={"type": "clipft_test_joint_arm"}))
    base = make_robot_from_config(DiffDriveBaseConfig(calibration_dir=tmp_path, base={"type": "clipft_test_wheels"}))
    assert isinstance(arm, adapters.EndEffectorArm) and isinstance(base, adapters.DiffDriveBase)
    assert type(arm.inner).__name__ == "FakeJointArm" and type(base.inner).__name__ == "FakeWheels"
    assert arm.action_features == {"delta_x": float, "delta_y": float}
    assert set(arm.observation_features) == {"x", "y", "z", "front"}
    assert base.action_features == {"linear.vel": float, "angular.vel": float}
    assert set(base.observation_features) == {"x", "y", "theta", "front"}


@pytest.mark.parametrize(
    "config, message",
    [
        (EndEffectorArmConfig(), "needs the wrapped robot's type"),
        (
            EndEffectorArmConfig(arm={"type": "no_such_arm"}),
            "unknown robot type 'no_such_arm'; known: .*so101_follower",
        ),
        (EndEffectorArmConfig(arm={"type": "so101_follower", "port": "/x", "use_degrees": False}), "use_degrees=true"),
        (EndEffectorArmConfig(arm={"type": "so101_follower", "prt": "/x"}), "so101_follower.*prt"),
        (DiffDriveBaseConfig(base={"type": "clipft_test_wheels"}, object_offset=0.0), "object_offset must be > 0"),
        (DiffDriveBaseConfig(base={"type": "clipft_test_wheels"}, start_pose=[0.0]), "start_pose is x, y"),
    ],
)
def test_bad_adapter_configs_say_what_is_wrong(config, message):
    with pytest.raises(ValueError, match=message):
        config.validate()


def test_the_arm_needs_a_urdf_and_placo_for_lerobots_kinematics(tmp_path):
    import importlib.util

    arm = EndEffectorArm(
        EndEffectorArmConfig(calibration_dir=tmp_path, arm={"type": "clipft_test_joint_arm"}), robot=FakeJointArm()
    )
    with pytest.raises(ValueError, match="needs --robot.urdf_path"):
        arm.connect()
    assert not arm.is_connected
    if importlib.util.find_spec("placo") is None:
        urdf = tmp_path / "arm.urdf"
        urdf.write_text("<robot name='arm'/>")
        arm.config.urdf_path = str(urdf)
        with pytest.raises(ImportError, match="pip install placo"):
            arm.connect()


def test_end_effector_moves_go_through_inverse_kinematics_and_keep_the_gripper(tmp_path):
    wrapped = FakeJointArm()
    arm = _arm(tmp_path, wrapped)
    arm.connect()
    assert arm.motor_names == ["shoulder_pan", "elbow_flex"]  # the gripper is not in the chain
    start = arm.get_observation()
    expected = PlanarKinematics().forward_kinematics(np.array([30.0, 60.0]))[:3, 3]
    np.testing.assert_allclose([start["x"], start["y"], start["z"]], expected)
    sent = arm.send_action({"delta_x": 0.01, "delta_y": -0.2})  # y clamped to the 0.03 m step
    assert sent == {"delta_x": pytest.approx(0.01), "delta_y": pytest.approx(-0.03)}
    after = arm.get_observation()
    assert after["x"] - start["x"] == pytest.approx(0.01) and after["y"] - start["y"] == pytest.approx(-0.03)
    assert after["z"] == pytest.approx(start["z"])
    assert wrapped.sent[-1]["gripper.pos"] == 12.0 and set(wrapped.sent[-1]) == set(wrapped.joints)
    arm.disconnect()
    assert not wrapped.connected


def test_an_unreachable_target_is_not_sent(tmp_path):
    wrapped = FakeJointArm()
    wrapped.joints.update({"shoulder_pan.pos": 0.0, "elbow_flex.pos": 1.0})  # nearly stretched: x ~ 0.35 m
    arm = _arm(tmp_path, wrapped)
    with SafeSession(arm):
        arm.get_observation()
        assert arm.send_action({"delta_x": 0.03, "delta_y": 0.0}) == {"delta_x": 0.0, "delta_y": 0.0}
        assert wrapped.sent == []  # nothing reached the arm
        assert arm.send_action({"delta_x": -0.03, "delta_y": 0.0})["delta_x"] == pytest.approx(-0.03)
        assert len(wrapped.sent) == 1


def test_a_lost_frame_of_the_wrapped_arm_stops_the_session(tmp_path):
    wrapped = FakeJointArm(FakeJointArmConfig(lose_frame_at=3))
    arm = _arm(tmp_path, wrapped)
    with pytest.raises(LostFrame, match="front"), SafeSession(arm):
        arm.get_observation()
        arm.get_observation()
    assert not wrapped.connected


def test_goal_oracle_drives_a_lerobot_arm_to_the_box_goal_through_the_adapter(tmp_path):
    task = REARRANGE_TASKS["box-rearrangement"]
    arm = _arm(tmp_path)
    config = dataclasses.replace(ControllerConfig(), **task.controller_overrides())
    with SafeSession(arm):
        start = arm.get_observation()
        goal = np.array([start["x"] - 0.10, start["y"] + 0.06, start["z"]])
        world = RobotWorld(arm, task.name, goal)
        records = run_trials(
            world, GoalScorer(), [None], task.episode_steps, task.success_distance, config, [np.random.default_rng(0)]
        )
    assert records.success_any.all() and records.distance[0, 0] > 0.1


def test_unicycle_integration_is_exact_on_arcs():
    pose = np.array([0.2, -0.1, 0.3])
    one = integrate_unicycle(pose, 0.2, 0.8, 1.5)
    many = pose
    for _ in range(3000):
        many = integrate_unicycle(many, 0.2, 0.8, 1.5 / 3000)
    np.testing.assert_allclose(one, many, atol=1e-9)
    half_turn = integrate_unicycle(np.zeros(3), 0.1, 0.5, math.pi / 0.5)  # radius 0.2 m
    np.testing.assert_allclose(half_turn, [0.0, 0.4, math.pi], atol=1e-12)
    np.testing.assert_allclose(integrate_unicycle(np.zeros(3), 0.1, 0.0, 2.0), [0.2, 0.0, 0.0])


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now

    def sleep(self, seconds):
        self.now += seconds


def test_base_commands_are_clamped_scaled_and_dead_reckoned_and_stop_on_disconnect(tmp_path):
    clock = FakeClock()
    wheels = FakeWheels()
    config = DiffDriveBaseConfig(
        calibration_dir=tmp_path,
        base={"type": "clipft_test_wheels"},
        linear_unit=0.5,
        max_linear=0.3,
        start_pose=[1.0, 2.0, 0.0],
    )
    base = DiffDriveBase(config, robot=wheels, clock=clock)
    base.connect()
    assert base.get_observation()["x"] == pytest.approx(1.25)  # the object 0.25 m ahead of the axle
    sent = base.send_action({"linear.vel": 0.9, "angular.vel": 0.0})
    assert sent == {"linear.vel": 0.3, "angular.vel": 0.0}  # clamped to max_linear
    assert wheels.sent[-1] == {"linear.vel": pytest.approx(0.6), "angular.vel": 0.0}  # in the base's units
    clock.now += 2.0
    observation = base.get_observation()
    assert observation["x"] == pytest.approx(1.0 + 0.6 + 0.25) and observation["theta"] == 0.0
    base.send_action({"linear.vel": 0.0, "angular.vel": 0.5})
    clock.now += math.pi
    observation = base.get_observation()
    assert observation["theta"] == pytest.approx(math.pi / 2)
    assert (observation["x"], observation["y"]) == (pytest.approx(1.6), pytest.approx(2.25))
    base.disconnect()
    assert wheels.sent[-1] == {"linear.vel": 0.0, "angular.vel": 0.0} and not wheels.connected


def test_goal_oracle_drives_a_lerobot_base_to_the_table_through_the_adapter(tmp_path):
    task = REARRANGE_TASKS["chair-rearrangement"]
    clock = FakeClock()
    config = DiffDriveBaseConfig(
        calibration_dir=tmp_path, base={"type": "clipft_test_wheels"}, start_pose=[-1.2, 0.7, 0.4]
    )
    base = DiffDriveBase(config, robot=FakeWheels(), clock=clock)
    controller = dataclasses.replace(ControllerConfig(), **task.controller_overrides())
    with SafeSession(base):
        world = RobotWorld(base, task.name, np.zeros(3), period_s=0.2, clock=clock, sleep=clock.sleep)
        records = run_trials(
            world,
            GoalScorer(scalar=True),
            [None],
            task.episode_steps,
            task.success_distance,
            controller,
            [np.random.default_rng(0)],
        )
    assert records.distance[0, 0] > 0.3 and records.success_any.all()
    assert clock.now == pytest.approx(0.2 * task.episode_steps)  # one control period per step


def test_record_and_run_flags_reach_the_wrapped_robots():
    from clipft.cli import _parse_config
    from clipft.robots.config_robots import wrapped_config
    from clipft.robots.record import RecordConfig
    from clipft.robots.run import RunConfig

    arm = "--robot.arm={type: so101_follower, port: /dev/ttyACM0, cameras: {front: {type: opencv, index_or_path: 0, width: 640, height: 480, fps: 30}}}"
    run = _parse_config(RunConfig, ["--robot.type=clipft_ee_arm", arm, "--robot.urdf_path=so101.urdf"])
    inner = wrapped_config(run.robot.arm, "arm")
    assert inner.port == "/dev/ttyACM0" and inner.cameras["front"].width == 640
    record = _parse_config(
        RecordConfig,
        ["--robot.type=clipft_diff_drive", "--robot.base={type: earthrover_mini_plus}", "--teleop.type=keyboard_rover"],
    )
    assert (record.robot.type, record.teleop.type) == ("clipft_diff_drive", "keyboard_rover")
    assert wrapped_config(record.robot.base, "base").type == "earthrover_mini_plus"


def test_a_bases_heading_can_come_from_the_marker_on_its_object(tmp_path):
    from clipft.robots.world import PositionSource

    class MarkerSource:  # a camera reading the chair's marker: it moved 0.1 m along +y, facing +y
        def __init__(self):
            self.poses = [(np.array([0.5, 0.0, 0.4]), 0.3), (np.array([0.5, 0.1, 0.4]), 0.3)]

        def pose(self, image, marker_id):
            return self.poses.pop(0)

    clock = FakeClock()
    base = DiffDriveBase(
        DiffDriveBaseConfig(calibration_dir=tmp_path, base={"type": "clipft_test_wheels"}), FakeWheels(), clock
    )
    with SafeSession(base):  # dead reckoning says theta = 0 (nothing was commanded)
        source = PositionSource("marker", 3, MarkerSource(), heading_offset=math.pi / 2 - 0.3)
        world = RobotWorld(base, "chair-rearrangement", np.zeros(3), source)
        world.reset()
        observation = world.observe()
    np.testing.assert_allclose(observation.robot[0, :2], [0.1, 0.0], atol=1e-12)  # along the heading, not across
    np.testing.assert_allclose(observation.object[0], [0.5, 0.1, 0.4])


def test_keyboard_xy_teleop_moves_with_arrow_keys_in_metres():
    import types

    from lerobot.teleoperators.utils import make_teleoperator_from_config

    from clipft.robots import ClipftKeyboardXY, ClipftKeyboardXYConfig

    teleop = make_teleoperator_from_config(ClipftKeyboardXYConfig(step=0.02))
    assert isinstance(teleop, ClipftKeyboardXY)
    teleop.connect(listener=False)  # key events below stand in for pynput's listener
    up, right, a = (
        types.SimpleNamespace(name="up"),
        types.SimpleNamespace(name="right"),
        types.SimpleNamespace(char="A"),
    )
    teleop.press(up)
    teleop.press(right)
    assert teleop.get_action() == {"delta_x": 0.02, "delta_y": 0.02}  # held keys act every step
    teleop.release(right)
    teleop.press(a)
    teleop.press(types.SimpleNamespace(name="shift"))  # not a direction: ignored
    assert teleop.get_action() == {"delta_x": -0.02, "delta_y": 0.02}
    teleop.release(up)
    teleop.release(a)
    assert teleop.get_action() == {"delta_x": 0.0, "delta_y": 0.0}
    flipped = ClipftKeyboardXY(ClipftKeyboardXYConfig(step=0.01, flip_y=True))
    flipped.connect(listener=False)
    flipped.press(up)
    assert flipped.get_action() == {"delta_x": 0.0, "delta_y": -0.01}
    flipped.press(types.SimpleNamespace(name="esc"))
    assert not flipped.is_connected


def test_keyboard_xy_teleop_without_pynput_says_how_to_get_it(monkeypatch):
    import sys

    from clipft.robots import ClipftKeyboardXY, ClipftKeyboardXYConfig

    monkeypatch.setitem(sys.modules, "pynput", None)  # import fails as on a machine without it
    with pytest.raises(ImportError, match="pip install pynput"):
        ClipftKeyboardXY(ClipftKeyboardXYConfig()).connect()
