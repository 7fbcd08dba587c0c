"""Simulated twins of the paper's real-robot tasks (section 5): chair- and box-rearrangement.

Two small MuJoCo scenes written for clipft (no downloads). In both, the robot is rigidly
attached to the object it moves, as in the paper ("we set the position of the robot to be the
same as that of the object"), so the robot is a kinematic body moved by its commands; MuJoCo
renders the scene (and computes positions) through the same fast offscreen settings as
:class:`clipft.sim.metaworld_scene.MetaWorldScene`, whose interface this class shares
(``reset(variation)``, ``step(action, substeps)``, ``render()``, ``success_distance``).

- **chair-rearrangement**: a two-wheeled base carrying a green chair, a table. Commands are the
  base's linear and angular velocity (unicycle kinematics, no wheel slip); one control step is
  0.2 s; success when the chair's position is inside the table's edge. The table's legs do not
  block the chair (the base is kinematic). The chair's position is ``CHAIR_AHEAD`` in front of
  the wheel axle, and the controller's two axes are the chair's displacement along the base's
  heading (paired with the linear velocity) and across it (paired with the angular velocity):
  for a point ahead of the axle the map from (v, w) to its velocity is invertible, so each input
  has a displacement of its own to divide by. A chair on the axle does not move when the base
  turns, so the paper's dV for the angular input would be a ratio of unrelated quantities.
- **box-rearrangement**: an arm holding a red box moves it by end-effector x/y displacements (1.0 s
  control steps), a yellow box stands on the table; success when the red box is within 0.05 m of
  the position exactly adjacent to the yellow box (touching its -y face). The red box cannot
  enter the yellow box: a move that would overlap it is stopped at contact, axis by axis.

Actions are normalised like MetaWorld's, ``[-1, 1]`` per input, times the scene's command limit
(``COMMAND_LIMITS``); the controller's commands are in the robot's own units (m, m/s, rad/s) and
are divided by that limit and clipped (``controller_action``): the limit is the speed clamp.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from clipft.sim.metaworld_scene import Observation, Variation, fast_renderer, load_simulator
from clipft.sim.perturb import PerturbationConfig, SceneLayout, TrialPerturbation
from clipft.tasks import TaskSpec

CAMERAS = ("corner4", "topview")
"""Fixed cameras of the rearrangement scenes (named like MetaWorld's: corner4 is the default view)."""

CHAIR_AHEAD = 0.25
"""Distance (m) of the chair's position ahead of the base's wheel axle."""
TABLE_HALF = (0.6, 0.4)
"""Half extents (m) of the chair scene's table top: the chair is 'under the table' inside them."""
BOX_HALF = 0.025
"""Half edge (m) of both cubes of the box scene."""
BOX_WORKSPACE = ((-0.22, 0.22), (0.12, 0.32))
"""x and y range (m) the arm can reach on the table (myCobot 280: ~0.28 m reach)."""

COMMAND_LIMITS = {
    "chair-rearrangement": np.array([0.5, 1.0]),  # m/s, rad/s
    "box-rearrangement": np.array([0.05, 0.05]),  # m per control step
}
"""Native value of a +-1 action per input (the speed clamp of each robot)."""

CONTROL_STEP_S = {"chair-rearrangement": 0.2, "box-rearrangement": 1.0}
"""Seconds per control step (paper section 5.2)."""

SURFACES = {
    "chair-rearrangement": {"floor": ("floor",), "walls": ("wall_back", "wall_side")},
    "box-rearrangement": {"table": ("table",)},
}
"""The geoms whose colour a perturbation changes (the chair's table is its goal, not a surface)."""
DISTRACTOR_AREA = {
    "chair-rearrangement": ((-3.4, 3.4, -3.4, 3.4, 0.0), 0.5, 1.0, 5.0),
    "box-rearrangement": ((-0.43, 0.43, -0.13, 0.53, 0.0), 0.02, 0.2, 0.5),
}
"""Per scene: where distractors may stand (x0, x1, y0, y1, z), the workspace's margin and height (m), and
the distractors' size (x the level's: the chair's room is seen from 5 m, the box's 5-cm cubes from 0.5 m)."""

_CHAIR_XML = """
<mujoco model="chair-rearrangement">
  <visual><global offwidth="640" offheight="640"/><quality offsamples="0"/></visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.78 0.76 0.72" rgb2="0.70 0.68 0.64" width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="6 6"/>
  </asset>
  <worldbody>
    <light pos="0 0 4" dir="0 0 -1" diffuse="0.8 0.8 0.8"/>
    <light pos="2 -2 3" dir="-0.5 0.5 -0.7" diffuse="0.4 0.4 0.4"/>
    <geom name="floor" type="plane" size="3.5 3.5 0.1" material="floor"/>
    <geom name="wall_back" type="box" pos="0 3.5 0.5" size="3.5 0.02 0.5" rgba="0.85 0.85 0.88 1"/>
    <geom name="wall_side" type="box" pos="-3.5 0 0.5" size="0.02 3.5 0.5" rgba="0.88 0.86 0.84 1"/>
    <body name="table" pos="0 0 0">
      <geom type="box" pos="0 0 0.72" size="0.6 0.4 0.02" rgba="0.55 0.35 0.2 1"/>
      <geom type="box" pos="0.56 0.36 0.35" size="0.03 0.03 0.35" rgba="0.45 0.28 0.15 1"/>
      <geom type="box" pos="-0.56 0.36 0.35" size="0.03 0.03 0.35" rgba="0.45 0.28 0.15 1"/>
      <geom type="box" pos="0.56 -0.36 0.35" size="0.03 0.03 0.35" rgba="0.45 0.28 0.15 1"/>
      <geom type="box" pos="-0.56 -0.36 0.35" size="0.03 0.03 0.35" rgba="0.45 0.28 0.15 1"/>
    </body>
    <body name="robot" mocap="true" pos="2 -1.5 0">
      <geom type="cylinder" pos="0 0 0.06" size="0.16 0.04" rgba="0.2 0.2 0.22 1"/>
      <geom type="cylinder" pos="0 0.17 0.06" euler="1.5708 0 0" size="0.06 0.015" rgba="0.05 0.05 0.05 1"/>
      <geom type="cylinder" pos="0 -0.17 0.06" euler="1.5708 0 0" size="0.06 0.015" rgba="0.05 0.05 0.05 1"/>
      <geom type="box" pos="0.12 0 0.11" size="0.03 0.06 0.01" rgba="0.9 0.9 0.9 1"/>
      <geom name="seat" type="box" pos="0.25 0 0.42" size="0.22 0.22 0.025" rgba="0.15 0.65 0.2 1"/>
      <geom type="box" pos="0.05 0 0.56" size="0.02 0.22 0.12" rgba="0.15 0.65 0.2 1"/>
      <geom type="cylinder" pos="0.43 0.18 0.26" size="0.02 0.14" rgba="0.1 0.45 0.15 1"/>
      <geom type="cylinder" pos="0.07 0.18 0.26" size="0.02 0.14" rgba="0.1 0.45 0.15 1"/>
      <geom type="cylinder" pos="0.43 -0.18 0.26" size="0.02 0.14" rgba="0.1 0.45 0.15 1"/>
      <geom type="cylinder" pos="0.07 -0.18 0.26" size="0.02 0.14" rgba="0.1 0.45 0.15 1"/>
    </body>
    <camera name="corner4" pos="3.4 -3.4 3.0" xyaxes="0.707 0.707 0 -0.346 0.346 0.872"/>
    <camera name="topview" pos="0 0 6.0" xyaxes="1 0 0 0 1 0"/>
  </worldbody>
</mujoco>
"""

# The box scene's corner4 camera looks down at 63 degrees from behind the arm's base, over the
# whole workspace with the reference markers. The first view, (0, -0.22, 0.50) at 50 degrees,
# looked at the workspace's front row past the base; its models read far moves of the box with
# the wrong sign more often (docs/experiments.md, "The box twin's camera").
_BOX_XML = """
<mujoco model="box-rearrangement">
  <visual><global offwidth="640" offheight="640"/><quality offsamples="0"/></visual>
  <worldbody>
    <light pos="0 0.2 1.5" dir="0 0 -1" diffuse="0.8 0.8 0.8"/>
    <light pos="0.6 -0.4 1.0" dir="-0.5 0.4 -0.8" diffuse="0.3 0.3 0.3"/>
    <geom name="table" type="box" pos="0 0.2 -0.01" size="0.45 0.35 0.01" rgba="0.82 0.80 0.76 1"/>
    <body name="arm_base" pos="0 0 0">
      <geom type="cylinder" pos="0 0 0.04" size="0.045 0.04" rgba="0.95 0.95 0.95 1"/>
      <geom type="cylinder" pos="0 0 0.12" size="0.03 0.05" rgba="0.9 0.9 0.92 1"/>
    </body>
    <body name="yellow_box" mocap="true" pos="0 0.25 0.025">
      <geom type="box" size="0.025 0.025 0.025" rgba="0.95 0.85 0.1 1"/>
    </body>
    <body name="robot" mocap="true" pos="0.1 0.15 0.025">
      <geom name="red_box" type="box" size="0.025 0.025 0.025" rgba="0.85 0.12 0.1 1"/>
      <geom type="cylinder" pos="0 0 0.045" size="0.018 0.02" rgba="0.25 0.25 0.28 1"/>
      <geom type="capsule" fromto="0 0 0.065 0 0 0.17" size="0.012" rgba="0.92 0.92 0.94 1"/>
    </body>
    <camera name="corner4" pos="0 -0.13 0.69" xyaxes="1 0 0 0 0.894 0.447"/>
    <camera name="topview" pos="0 0.22 0.75" xyaxes="1 0 0 0 1 0"/>
  </worldbody>
</mujoco>
"""


REFERENCE_MARKERS = {1: (-0.2, 0.09), 2: (0.2, 0.09), 3: (0.27, 0.40), 4: (-0.27, 0.40)}
"""ArUco ids and table positions (m) of the box scene's reference markers (``markers=True``)."""
MARKER_TILE = 0.06
"""Side (m) of a reference marker's tile; its black square is MARKER_BLACK of it."""
MARKER_BLACK = 120 / 160
"""Fraction of a tile that is the marker itself (``markers.marker_png``'s 120 px in 160)."""
RED_MARKER, YELLOW_MARKER = 0, 5
"""ArUco ids on the top faces of the red and yellow boxes (``markers=True``)."""


def integrate_unicycle(pose: np.ndarray, linear: float, angular: float, seconds: float) -> np.ndarray:
    """Axle pose (x, y, heading) after holding (linear m/s, angular rad/s) for ``seconds`` (exact arcs,
    a straight line when angular = 0): the base twin's motion and a real base's dead reckoning."""
    x, y, heading = pose
    turn = angular * seconds
    if abs(turn) < 1e-12:
        return np.array([x + linear * seconds * math.cos(heading), y + linear * seconds * math.sin(heading), heading])
    radius = linear / angular
    return np.array(
        [
            x + radius * (math.sin(heading + turn) - math.sin(heading)),
            y - radius * (math.cos(heading + turn) - math.cos(heading)),
            heading + turn,
        ]
    )


def along_and_across(moved: np.ndarray, heading: float) -> np.ndarray:
    """A planar displacement in the frame of a base heading ``heading``: (along it, across it to the left)."""
    cos, sin = math.cos(heading), math.sin(heading)
    return np.array([moved[0] * cos + moved[1] * sin, -moved[0] * sin + moved[1] * cos])


def success_distance(task_name: str, obj: np.ndarray, target: np.ndarray) -> float:
    """Box: distance (m) to the adjacent position. Chair: how far (m) outside the table's edge
    the chair's position is (0 inside, so the tolerance is 0); the table's centre is ``target``."""
    offset = np.asarray(obj, dtype=np.float64)[:2] - np.asarray(target, dtype=np.float64)[:2]
    if task_name == "chair-rearrangement":
        return float(np.linalg.norm(np.maximum(np.abs(offset) - np.array(TABLE_HALF), 0.0)))
    return float(np.linalg.norm(offset))


def _replace_once(xml: str, old: str, new: str) -> str:
    if xml.count(old) != 1:
        raise AssertionError(f"scene XML: expected one {old[:40]!r}")
    return xml.replace(old, new)


def _with_markers(xml: str) -> tuple[str, dict[str, bytes]]:
    """The box scene with ArUco markers: reference tiles on the table, one on each box's top face;
    the arm then grips the red box from behind so its marker stays visible."""
    from clipft.sim.markers import marker_png

    ids = [RED_MARKER, YELLOW_MARKER, *REFERENCE_MARKERS]
    assets = {f"marker{i}.png": marker_png(i) for i in ids}
    textures = "".join(
        f'<texture name="marker{i}" type="2d" file="marker{i}.png"/><material name="marker{i}" texture="marker{i}"/>'
        for i in ids
    )
    tiles = "".join(
        f'<geom type="box" pos="{x} {y} 0.0005" size="{MARKER_TILE / 2} {MARKER_TILE / 2} 0.0005" material="marker{i}"/>'
        for i, (x, y) in REFERENCE_MARKERS.items()
    )
    top = f'size="{BOX_HALF} {BOX_HALF} 0.0005" pos="0 0 {BOX_HALF + 0.0005}"'
    xml = _replace_once(xml, "<worldbody>", f"<asset>{textures}</asset><worldbody>{tiles}")
    xml = _replace_once(
        xml,
        '<geom type="box" size="0.025 0.025 0.025" rgba="0.95 0.85 0.1 1"/>',
        f'<geom type="box" size="0.025 0.025 0.025" rgba="0.95 0.85 0.1 1"/><geom type="box" {top} material="marker{YELLOW_MARKER}"/>',
    )
    xml = _replace_once(
        xml,
        '<geom type="cylinder" pos="0 0 0.045" size="0.018 0.02" rgba="0.25 0.25 0.28 1"/>\n'
        '      <geom type="capsule" fromto="0 0 0.065 0 0 0.17" size="0.012" rgba="0.92 0.92 0.94 1"/>',
        f'<geom type="box" {top} material="marker{RED_MARKER}"/>'
        '<geom type="box" pos="0 0.033 0.02" size="0.02 0.008 0.012" rgba="0.25 0.25 0.28 1"/>'
        '<geom type="capsule" fromto="0 0.04 0.02 0 0.09 0.17" size="0.012" rgba="0.92 0.92 0.94 1"/>',
    )
    return xml, assets


@dataclass
class _State:
    position: np.ndarray
    """Object (= robot) position, (3,)."""
    heading: float
    """Base heading (rad); 0 for the box."""
    along: float
    """Chair displacement accumulated along the base's heading (controller axis 0)."""
    across: float
    """Chair displacement accumulated across the heading, to the left (controller axis 1)."""
    start: np.ndarray
    goal: np.ndarray
    obstacle: np.ndarray
    """Yellow box centre (box scene) or table centre (chair scene)."""


def _variation_rng(task_name: str, variation: Variation) -> np.random.Generator:
    import zlib

    return np.random.default_rng([variation.seed, variation.index, zlib.crc32(task_name.encode())])


class RearrangeScene:
    """One rearrangement scene with clipft's camera and fast offscreen renderer."""

    def __init__(
        self,
        task: TaskSpec,
        camera: str = "corner4",
        image_size: int = 224,
        max_steps: int | None = None,
        markers: bool = False,
        perturbation: PerturbationConfig | None = None,
    ):
        """``markers``: the box scene with ArUco markers (the fiducial position source's test bench).
        ``perturbation``: what each trial's ``perturb(seed)`` changes in the images (None or all off: nothing)."""
        if task.name not in COMMAND_LIMITS:
            raise ValueError(f"{task.name!r} is not a rearrangement task; known: {', '.join(COMMAND_LIMITS)}")
        if camera not in CAMERAS:
            raise ValueError(f"camera {camera!r}: the {task.name} scene has cameras {', '.join(CAMERAS)}")
        mujoco = load_simulator()
        self._mujoco = mujoco
        self.task = task
        self.camera = camera
        self.image_size = image_size
        self.max_steps = max_steps if max_steps is not None else task.episode_steps
        self.chair = task.name == "chair-rearrangement"
        if markers and self.chair:
            raise ValueError("markers=True: only the box scene carries fiducial markers")
        xml, assets = _with_markers(_BOX_XML) if markers else (_CHAIR_XML if self.chair else _BOX_XML, {})
        self.model = mujoco.MjModel.from_xml_string(xml, assets=assets)
        self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, image_size)
        self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, image_size)
        self.data = mujoco.MjData(self.model)
        self._robot_mocap = self.model.body("robot").mocapid[0]
        self._yellow_mocap = None if self.chair else self.model.body("yellow_box").mocapid[0]
        self.limits = COMMAND_LIMITS[task.name]
        self.dt = CONTROL_STEP_S[task.name]
        self._renderer = None
        self._state: _State | None = None
        self.steps_taken = 0
        self.markers = markers
        self.perturbation = perturbation if perturbation is not None and perturbation.active else None
        self.appearance: TrialPerturbation | None = None
        """This trial's drawn perturbation (``perturb``); None: the scene as written."""

    # -- variations -------------------------------------------------------------------------
    def _draw(self, variation: Variation) -> _State:
        rng = _variation_rng(self.task.name, variation)
        if self.chair:
            centre = np.zeros(3)
            radius = rng.uniform(1.3, 2.0)
            angle = rng.uniform(-5 * math.pi / 6, math.pi / 3)  # the camera's side of the table
            position = np.array([radius * math.cos(angle), radius * math.sin(angle), 0.0])
            heading = float(rng.uniform(-math.pi, math.pi))
            return _State(position, heading, 0.0, 0.0, position.copy(), centre.copy(), centre)
        (x0, x1), (y0, y1) = BOX_WORKSPACE
        yellow = np.array([rng.uniform(x0 + 0.06, x1 - 0.06), rng.uniform(y0 + 0.09, y1 - 0.02), BOX_HALF])
        goal = yellow - np.array([0.0, 2 * BOX_HALF, 0.0])  # touching the yellow box's -y face
        while True:
            position = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1), BOX_HALF])
            if np.linalg.norm((position - goal)[:2]) > 0.12 and not self._overlaps(position, yellow):
                break
        return _State(position, 0.0, 0.0, 0.0, position.copy(), goal, yellow)

    @staticmethod
    def _overlaps(position: np.ndarray, yellow: np.ndarray) -> bool:
        return bool(np.all(np.abs((position - yellow)[:2]) < 2 * BOX_HALF - 1e-9))

    # -- the scene interface ---------------------------------------------------------------
    def reset(self, variation: Variation) -> Observation:
        """Reset into a variation; a perturbed scene then needs the trial's ``perturb(seed)`` before it renders."""
        self.appearance = None
        self._state = self._draw(variation)
        self.steps_taken = 0
        if self._yellow_mocap is not None:
            self.data.mocap_pos[self._yellow_mocap] = self._state.obstacle
        self._sync()
        return self._observation()

    def perturb(self, seed) -> TrialPerturbation | None:
        """Draw this trial's perturbation from ``seed`` for the scene as it was reset (None when none is configured)."""
        from clipft.sim.perturb import sample_perturbation

        if self.perturbation is None:
            return None
        self.appearance = sample_perturbation(self.perturbation, seed, self.perturbation_layout())
        return self.appearance

    def perturbation_layout(self) -> SceneLayout:
        """The camera, surfaces, free floor or table and the workspace of the scene as it is (``perturb``):
        the robot and object from their start, the goal and the obstacle (the table's top, the yellow box,
        the arm's base and the reach of the box's arm, the reference markers)."""
        from clipft.sim.perturb import camera_frame, named_geoms, workspace_points

        area, margin, height, scale = DISTRACTOR_AREA[self.task.name]
        state = self._state
        if self.chair:
            half = np.array(TABLE_HALF)
            corners = [np.array([x, y, 0.74]) for x in (-half[0], half[0]) for y in (-half[1], half[1])]
            points = [state.position, self.data.mocap_pos[self._robot_mocap], state.goal, *corners]
        else:
            (x0, x1), (y0, y1) = BOX_WORKSPACE
            reach = [np.array([x, y, 2 * BOX_HALF]) for x in (x0, x1) for y in (y0, y1)]
            markers = [np.array([x, y, 0.0]) for x, y in REFERENCE_MARKERS.values()] if self.markers else []
            points = [state.position, state.goal, state.obstacle, np.zeros(3), *reach, *markers]
        position, axes, tan_half = camera_frame(self.model, self.data, self.camera)
        return SceneLayout(
            camera_position=position,
            camera_axes=axes,
            tan_half_fovy=tan_half,
            surfaces={name: named_geoms(self.model, names) for name, names in SURFACES[self.task.name].items()},
            table=area,
            workspace=(workspace_points(np.array(points), margin, area[4], area[4] + height),),
            object_scale=scale,
        )

    @property
    def goal(self) -> np.ndarray:
        """The object's goal position (m)."""
        return self._state.goal.copy()

    @property
    def heading(self) -> float:
        """The base's heading (rad; 0 for the box)."""
        return float(self._state.heading)

    @property
    def obstacle(self) -> np.ndarray:
        """The yellow box's centre (box scene) or the table's centre (chair scene), m."""
        return self._state.obstacle.copy()

    def place_object(self, position: np.ndarray) -> Observation:
        """Put the object (and so the robot) at ``position`` (x, y; z kept), e.g. at its goal."""
        self._state.position[:2] = np.asarray(position, dtype=np.float64)[:2]
        self._sync()
        return self._observation()

    def controller_action(self, command: np.ndarray) -> np.ndarray:
        """The controller's per-axis command in the robot's units -> a normalised, clamped action."""
        command = np.asarray(command, dtype=np.float64)[: len(self.limits)]
        return np.clip(command / self.limits, -1.0, 1.0)

    def step(self, action: np.ndarray, substeps: int = 1, evaluate: bool = True) -> tuple[Observation, dict]:
        """Apply one normalised action (first two entries used) for one control step.

        ``substeps`` and ``evaluate`` are MetaWorld's scene interface; here they change nothing: the
        base's arc is integrated exactly, the box moves in a straight line, and success is cheap.
        """
        if self._state is None:
            raise RuntimeError("reset the scene before stepping it")
        if self.steps_taken >= self.max_steps:
            raise ValueError("You must reset the scene once the episode is over")
        action = np.clip(np.asarray(action, dtype=np.float64)[:2], -1.0, 1.0) * self.limits
        state = self._state
        if self.chair:
            linear, angular = action
            heading_before, chair_before = state.heading, state.position.copy()
            axle = state.position[:2] - CHAIR_AHEAD * np.array([math.cos(state.heading), math.sin(state.heading)])
            *axle, state.heading = integrate_unicycle(np.array([*axle, state.heading]), linear, angular, self.dt)
            state.position[:2] = axle + CHAIR_AHEAD * np.array([math.cos(state.heading), math.sin(state.heading)])
            along, across = along_and_across(state.position[:2] - chair_before[:2], heading_before)
            state.along += along
            state.across += across
        else:
            for axis in (0, 1):  # stop at contact with the yellow box, axis by axis
                moved = state.position.copy()
                moved[axis] += action[axis]
                (x0, x1), (y0, y1) = BOX_WORKSPACE
                moved[0] = min(max(moved[0], x0), x1)
                moved[1] = min(max(moved[1], y0), y1)
                if self._overlaps(moved, state.obstacle):
                    gap = abs(state.position[axis] - state.obstacle[axis]) - 2 * BOX_HALF
                    moved[axis] = state.position[axis] + math.copysign(max(gap, 0.0), action[axis])
                state.position = moved
        self.steps_taken += 1
        self._sync()
        observation = self._observation()
        return observation, self.evaluate(observation, action)

    def _sync(self) -> None:
        state = self._state
        base = state.position.copy()
        if self.chair:  # the body's origin is the wheel axle
            base[:2] -= CHAIR_AHEAD * np.array([math.cos(state.heading), math.sin(state.heading)])
        self.data.mocap_pos[self._robot_mocap] = base
        half = state.heading / 2
        self.data.mocap_quat[self._robot_mocap] = [math.cos(half), 0.0, 0.0, math.sin(half)]
        self._mujoco.mj_forward(self.model, self.data)

    def _observation(self) -> Observation:
        state = self._state
        position = state.position.copy()
        control = np.array([state.along, state.across, 0.0]) if self.chair else position.copy()
        raw = np.concatenate([position, [state.heading], position, state.goal])
        return Observation(
            robot_position=position,
            gripper_opening=1.0,
            object_position=position.copy(),
            target_position=state.goal.copy(),
            raw=raw,
            control_position=control,
        )

    def evaluate(self, observation: Observation, action: np.ndarray) -> dict:
        """The info of the step that gave ``observation`` (as MetaWorld's scene)."""
        return {"success": self.success_distance(observation) <= self.task.success_distance}

    def success_distance(self, observation: Observation) -> float:
        return success_distance(self.task.name, observation.object_position, observation.target_position)

    def open_renderer(self) -> None:
        if self._renderer is None:
            self._renderer = fast_renderer(self.model, self.image_size)

    def render(self) -> np.ndarray:
        """The camera image as uint8 (H, W, 3), perturbed as this trial draws it (``perturb``)."""
        if self.perturbation is not None and self.appearance is None:
            raise RuntimeError("a perturbed scene renders only after perturb(seed), once per reset")
        self.open_renderer()
        self._renderer.update_scene(self.data, camera=self.camera)
        if self.appearance is not None:
            self.appearance.apply(self._renderer.scene)
        image = np.ascontiguousarray(self._renderer.render())
        if self.appearance is not None and self.appearance.config.corrupts_images:
            image = self.appearance.corrupt(image)
        return image

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class RearrangeExpert:
    """Scripted behaviour for collection, with MetaWorld's policy interface: ``get_action(raw)``.

    ``raw`` is the scene's observation vector (position, heading, object, goal = raw[-3:]), so
    the collector's 'away' phase can aim it at the episode's start like MetaWorld's experts.
    """

    def __init__(self, task_name: str):
        if task_name not in COMMAND_LIMITS:
            raise ValueError(f"no scripted expert for {task_name!r}")
        self.chair = task_name == "chair-rearrangement"
        self.limits = COMMAND_LIMITS[task_name]

    def get_action(self, raw: np.ndarray) -> np.ndarray:
        position, heading, goal = raw[0:3], float(raw[3]), raw[-3:]
        offset = goal - position
        if self.chair:  # turn towards the goal, drive while roughly facing it
            error = math.atan2(offset[1], offset[0]) - heading
            error = (error + math.pi) % (2 * math.pi) - math.pi
            angular = 2.0 * error  # rad/s
            linear = min(self.limits[0], float(np.linalg.norm(offset[:2]))) * max(0.0, math.cos(error))  # m/s
            command = np.array([linear, angular])
        else:
            command = offset[:2]
        action = np.clip(command / self.limits, -1.0, 1.0)
        return np.array([action[0], action[1], 0.0, 1.0])
