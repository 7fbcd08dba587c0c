"""MetaWorld v3 scenes as clipft sees them: named observations and the one rendering function.

Collection and evaluation both go through :class:`MetaWorldScene`, so the images a model is
trained on are exactly the images the controller scores at evaluation time (same camera,
size, flip, hidden goal marker and render settings).
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from clipft.sim.frustum import HIDDEN_GEOM_GROUP, FrustumCull, is_fixed_camera, narrow_frustum
from clipft.sim.perturb import PerturbationConfig, SceneLayout, TrialPerturbation
from clipft.tasks import TaskSpec

CAMERAS = ("corner4", "corner", "corner2", "corner3", "topview", "behindGripper", "gripperPOV")
"""Cameras of MetaWorld's Sawyer scenes. corner4 (the default) shows arm, handle and fixture."""

FLIPPED_CAMERAS = frozenset({"corner", "corner2", "corner3", "corner4"})
"""Cameras whose images come out rotated 180 degrees and are flipped upright."""

VARIATIONS_PER_SEED = 50
"""MetaWorld's MT1 benchmark draws 50 object/goal variations per seed."""

GL_HELP = (
    "MuJoCo could not open an OpenGL context for offscreen rendering. On Debian/Ubuntu install "
    "EGL with `apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1` and set MUJOCO_GL=egl "
    "(clipft's default), or install `libosmesa6` and set MUJOCO_GL=osmesa."
)


class RenderBackendError(RuntimeError):
    """No usable OpenGL backend for MuJoCo's offscreen renderer."""


def select_gl_backend() -> str:
    """Choose MuJoCo's GL backend before mujoco is imported (EGL unless the user set one)."""
    return os.environ.setdefault("MUJOCO_GL", "egl")


select_gl_backend()  # before anything imports mujoco (metaworld does, on import)


@dataclass(frozen=True)
class Observation:
    """A MetaWorld observation split into named parts (the 39-vector's layout, in one place)."""

    robot_position: np.ndarray
    """End-effector (hand body) position, obs[0:3]."""
    gripper_opening: float
    """Gripper opening, obs[3]."""
    object_position: np.ndarray
    """Handle position, obs[4:7]."""
    target_position: np.ndarray
    """The handle's goal position (the environment's ``_target_pos``)."""
    raw: np.ndarray
    """The full 39-vector, as MetaWorld's scripted policies expect it."""
    control_position: np.ndarray | None = None
    """The robot's coordinates along the controller's axes, where they are not ``robot_position``
    (a wheeled base: distance driven along its heading, heading angle, 0)."""

    @staticmethod
    def from_env(env, raw: np.ndarray) -> Observation:
        return Observation(
            robot_position=np.asarray(raw[0:3], dtype=np.float64).copy(),
            gripper_opening=float(raw[3]),
            object_position=np.asarray(raw[4:7], dtype=np.float64).copy(),
            target_position=np.asarray(env._target_pos, dtype=np.float64).copy(),
            raw=np.asarray(raw, dtype=np.float64).copy(),
        )

    @property
    def y(self) -> float:
        """The paper's label y = -||r_o - x_o||: minus the 3D handle-to-target distance."""
        return -float(np.linalg.norm(self.target_position - self.object_position))


METAWORLD_SURFACES = {"table": ((), ("tablelink",)), "floor": (("floor",), ()), "walls": ((), ("RetainingWall",))}
"""The surfaces of MetaWorld's Sawyer scenes whose colour a perturbation changes: (geom names, body names)."""
WORKSPACE_MARGIN = 0.08
"""Distractors keep this far (m) from the robot's, object's, goal's and fixtures' positions at reset."""
WORKSPACE_HEIGHT = 0.35
"""The workspace box a distractor must not hide reaches at least this high (m) above the table."""


FAST_MESH_CELL = 0.004
"""Mesh simplification of a rendered model view (eval's fast path, collect's ``view_size``):
4 mm cells (``simplified_meshes``), invisible at 112 px."""


@dataclass(frozen=True)
class ImageView:
    """What a model sees of the camera image: ``crop`` (x0, y0, x1, y1 in pixels of the
    ``camera_size`` x ``camera_size`` image; empty: all of it) resized to ``size`` x ``size``.

    A scene given a view renders exactly that region straight at ``size`` (the camera's frustum
    narrowed to the crop), instead of the whole camera image for a crop and bicubic resize after:
    the same geometry, about a quarter of the pixels for a 112-px model, no resize.
    """

    camera_size: int
    crop: tuple[int, ...]
    size: int

    def __post_init__(self) -> None:
        if self.crop:
            x0, y0, x1, y1 = self.crop
            if not (0 <= x0 < x1 <= self.camera_size and 0 <= y0 < y1 <= self.camera_size):
                raise ValueError(f"crop {list(self.crop)} is not inside the {self.camera_size}-px camera image")
        if self.size < 1:
            raise ValueError(f"view size must be >= 1, got {self.size}")

    def box(self, flipped: bool) -> tuple[float, float, float, float]:
        """The crop as fractions (left, top, right, bottom) of MuJoCo's unflipped image."""
        x0, y0, x1, y1 = self.crop or (0, 0, self.camera_size, self.camera_size)
        if flipped:  # the stored image is MuJoCo's rotated 180 degrees
            x0, y0, x1, y1 = self.camera_size - x1, self.camera_size - y1, self.camera_size - x0, self.camera_size - y0
        return tuple(value / self.camera_size for value in (x0, y0, x1, y1))


@dataclass(frozen=True)
class Variation:
    """One MetaWorld task variation: ``MT1(env_id, seed=seed).train_tasks[index]``."""

    seed: int
    index: int

    @staticmethod
    def for_episode(base_seed: int, episode: int) -> Variation:
        """Episode ``e`` of a run seeded ``s`` uses variation ``e % 50`` of ``MT1(seed=s + e // 50)``."""
        return Variation(seed=base_seed + episode // VARIATIONS_PER_SEED, index=episode % VARIATIONS_PER_SEED)


def _import_torch_before_gl() -> None:
    """Import torch (and triton) before the first GL context exists.

    Mesa's llvmpipe and triton each carry LLVM; importing triton after llvmpipe has loaded
    segfaults (seen with torch 2.14 + Mesa 22). Loading torch first is harmless.
    """
    try:
        import torch  # noqa: F401
        import torchvision  # noqa: F401  (lerobot and open_clip import it, and it pulls in triton)
    except ImportError:
        pass


def load_simulator():
    """Import mujoco (and so metaworld) safely: GL backend chosen, torch first, clear errors."""
    select_gl_backend()
    _import_torch_before_gl()
    try:
        import mujoco
    except RuntimeError as error:  # e.g. "invalid value for environment variable MUJOCO_GL"
        raise render_backend_error(error) from error
    return mujoco


def render_backend_error(error: Exception) -> RenderBackendError:
    """The error, with the fix, for a GL context or renderer that could not be made."""
    return RenderBackendError(f"{GL_HELP} (MUJOCO_GL={os.environ.get('MUJOCO_GL')}: {error})")


def fast_scene_flags(scene) -> None:
    """clipft's fast settings on an ``mjvScene``: no shadows or reflections (same geometry)."""
    mujoco = load_simulator()
    scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
    scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0


def fast_renderer(model, image_size: int):
    """MuJoCo's offscreen renderer with clipft's fast settings (``fast_scene_flags``);
    raises RenderBackendError, with the fix, when no GL backend works."""
    mujoco = load_simulator()
    try:
        renderer = mujoco.Renderer(model, image_size, image_size)
    except Exception as error:  # mujoco raises FatalError or RuntimeError depending on the backend
        raise render_backend_error(error) from error
    fast_scene_flags(renderer.scene)
    return renderer


class SceneOnly:
    """A ``mujoco.Renderer``'s scene half without its GL half: the model drawn, an ``mjvScene`` with
    the fast settings (``fast_renderer``'s) and ``update_scene``, for scenes that another context draws."""

    def __init__(self, model, max_geom: int = 10000):
        mujoco = load_simulator()
        self._mujoco = mujoco
        self.model = model
        self.scene = mujoco.MjvScene(model, maxgeom=max_geom)  # mujoco.Renderer's default size
        fast_scene_flags(self.scene)
        self._option = mujoco.MjvOption()
        self._cameras: dict[str, object] = {}

    def update_scene(self, data, camera: str, sites: bool = True) -> None:
        """``mujoco.Renderer.update_scene`` for a named fixed camera; ``sites`` False: no sites drawn."""
        mujoco = self._mujoco
        if camera not in self._cameras:
            view = mujoco.MjvCamera()
            view.type = mujoco.mjtCamera.mjCAMERA_FIXED
            view.fixedcamid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
            self._cameras[camera] = view
        groups = self._option.sitegroup.copy()
        if not sites:
            self._option.sitegroup[:] = 0
        try:
            mujoco.mjv_updateScene(
                self.model, data, self._option, None, self._cameras[camera], mujoco.mjtCatBit.mjCAT_ALL, self.scene
            )
        finally:
            self._option.sitegroup[:] = groups


def _subtree(model, root: str) -> np.ndarray:
    """A mask over the model's bodies: ``root`` and every body below it (none when it is missing)."""
    mujoco = load_simulator()
    inside = np.zeros(model.nbody, dtype=bool)
    first = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, root)
    if first < 0:
        return inside
    inside[first] = True
    for body in range(first + 1, model.nbody):  # MuJoCo orders bodies so that parents come first
        inside[body] = inside[model.body_parentid[body]]
    return inside


def world_fixed_geoms(model) -> np.ndarray:
    """Which geoms (a mask over the model's) are on bodies welded to the world (no joint or mocap
    body above them): they move only when a reset moves their body (MetaWorld places its fixtures so)."""
    bodies = model.geom_bodyid
    return (model.body_weldid[bodies] == 0) & (model.body_mocapid[bodies] < 0)


def fixed_lights(model) -> bool:
    """Whether every light is fixed in the world, so that a world-fixed geom looks the same in every frame."""
    load_simulator()
    import mujoco

    return bool(
        np.all(model.body_weldid[model.light_bodyid] == 0)
        and np.all(model.body_mocapid[model.light_bodyid] < 0)
        and np.all(model.light_mode == mujoco.mjtCamLight.mjCAMLIGHT_FIXED)
    )


def simplified_meshes(model, cell: float):
    """A copy of ``model`` for rendering only, its meshes simplified by vertex clustering: the
    vertices in each ``cell``-metre grid cell merge into one, faces that collapse are dropped.

    The bodies, geoms and materials are the model's, so MuJoCo draws the simulation's data with it;
    only the renderer's triangles change (the Sawyer's visual meshes carry 68k faces, far more than
    a 112-px image resolves; 4 mm cells keep 28k). Face counts shrink in place, arrays keep their size.
    """

    simple = copy.copy(model)
    for mesh in range(simple.nmesh):
        first_vertex, vertices = simple.mesh_vertadr[mesh], simple.mesh_vertnum[mesh]
        first_face, faces = simple.mesh_faceadr[mesh], simple.mesh_facenum[mesh]
        cells = np.floor(simple.mesh_vert[first_vertex : first_vertex + vertices] / cell).astype(np.int64)
        _, representative, inverse = np.unique(cells, axis=0, return_index=True, return_inverse=True)
        merged = representative[inverse.ravel()][simple.mesh_face[first_face : first_face + faces]]
        kept = np.flatnonzero(
            (merged[:, 0] != merged[:, 1]) & (merged[:, 1] != merged[:, 2]) & (merged[:, 0] != merged[:, 2])
        )
        _, unique = np.unique(np.sort(merged[kept], axis=1), axis=0, return_index=True)
        kept = kept[np.sort(unique)]
        block = slice(first_face, first_face + len(kept))
        simple.mesh_face[block] = merged[kept]
        for per_face in (simple.mesh_facenormal, simple.mesh_facetexcoord):
            if per_face.size:
                per_face[block] = per_face[first_face : first_face + faces][kept].copy()
        simple.mesh_facenum[mesh] = len(kept)
    return simple


@lru_cache(maxsize=4)
def _benchmark(env_id: str, seed: int):
    load_simulator()
    import metaworld

    return metaworld.MT1(env_id, seed=seed)


def metaworld_task_ids() -> list[str]:
    """All MetaWorld v3 environment ids."""
    load_simulator()
    from metaworld.env_dict import ALL_V3_ENVIRONMENTS

    return sorted(ALL_V3_ENVIRONMENTS)


class MetaWorldScene:
    """One MetaWorld environment with clipft's camera and fast offscreen renderer."""

    def __init__(
        self,
        task: TaskSpec,
        camera: str = "corner4",
        image_size: int = 224,
        max_steps: int | None = None,
        view: ImageView | None = None,
        mesh_cell: float = 0.0,
        perturbation: PerturbationConfig | None = None,
    ):
        """``view``: render only a model's view of the ``image_size`` camera image (its crop, at
        its input size); None: the whole camera image, as collected. ``mesh_cell`` > 0: render
        meshes simplified to that grid (metres, ``simplified_meshes``); 0: as MetaWorld has them.
        ``perturbation``: what each trial's ``perturb(seed)`` changes in the images (None or all off:
        nothing); image corruptions need the whole camera image (no view)."""
        if view is not None and view.camera_size != image_size:
            raise ValueError(f"view of a {view.camera_size}-px camera image, but the camera renders {image_size} px")
        if camera not in CAMERAS:
            raise ValueError(f"unknown camera {camera!r}; MetaWorld cameras: {', '.join(CAMERAS)}")
        if perturbation is not None and perturbation.corrupts_images and view is not None:
            raise ValueError(
                "image corruptions (noise, blur, jpeg) apply to the whole camera image, not a model's view"
            )
        mujoco = load_simulator()

        self.task = task
        self.camera = camera
        self.image_size = image_size
        self.view = view
        self.mesh_cell = mesh_cell
        self._mujoco = mujoco
        benchmark = _benchmark(task.env_id, 0)
        self.env = benchmark.train_classes[task.env_id]()
        self.env.max_path_length = max_steps if max_steps is not None else task.episode_steps
        model = self.env.model
        # Fast settings: no multisampling (set before the renderer allocates its buffers),
        # no shadows or reflections. ~10x faster on llvmpipe, same geometry.
        model.vis.quality.offsamples = 0
        rendered = view.size if view is not None else image_size
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, rendered)
        model.vis.global_.offheight = max(model.vis.global_.offheight, rendered)
        for site in (
            "goal",
            "goal_reach",
            "goal_push",
            "goal_pick_place",
        ):  # hide goal markers: the model must not see the answer
            try:
                model.site(site).rgba[3] = 0.0
            except KeyError:  # not every MetaWorld scene has every marker
                pass
        self._renderer = None  # made on first render: trials that only need positions never open GL
        self._scene_only: SceneOnly | None = None  # for a renderer of several scenes (updated_scene)
        self._cull: FrustumCull | None = None  # a view's frustum, set up on the first frame
        self._fixed_geoms: np.ndarray | None = None  # world_fixed_geoms of the rendered model, on first use
        self._flip = camera in FLIPPED_CAMERAS
        self._box = view.box(self._flip) if view is not None else None
        self._fixed_camera = is_fixed_camera(model, camera)
        self.perturbation = perturbation if perturbation is not None and perturbation.active else None
        self.appearance: TrialPerturbation | None = None
        """This trial's drawn perturbation (``perturb``); None: the scene as MetaWorld draws it."""

    def reset(self, variation: Variation) -> Observation:
        """Reset into a task variation and return the first (fresh) observation. A perturbed scene
        then needs the trial's ``perturb(seed)`` before it renders."""
        self.appearance = None
        benchmark = _benchmark(self.task.env_id, variation.seed)
        self.env.set_task(benchmark.train_tasks[variation.index])
        self.env.reset()
        # The first observation after reset can be stale (window-close reports the handle
        # at x=0.01 while it is at 0.21): recompute positions, then read a fresh observation.
        self._mujoco.mj_forward(self.env.model, self.env.data)
        raw = self.env._get_obs()
        return Observation.from_env(self.env, raw)

    def perturb(self, seed) -> TrialPerturbation | None:
        """Draw this trial's perturbation from ``seed`` (its seed sequence) for the scene as it was reset
        (the distractors keep off its robot, object, goal and fixtures); None when none is configured."""
        from clipft.sim.perturb import sample_perturbation

        if self.perturbation is None:
            return None
        self.appearance = sample_perturbation(self.perturbation, seed, self.perturbation_layout())
        if self._cull is not None:  # a view's frustum is the camera's: read it again from the moved camera
            self._cull.restore()
            self._cull = None
        return self.appearance

    def perturbation_layout(self) -> SceneLayout:
        """The camera, surfaces, table and workspace of the scene in its current state (``perturb``)."""
        from clipft.sim.perturb import camera_frame, named_geoms, workspace_points

        model, data, env = self.env.model, self.env.data, self.env
        surfaces = {name: named_geoms(model, *names) for name, names in METAWORLD_SURFACES.items()}
        table = surfaces["table"]
        boxes = [
            geom
            for geom in table
            if model.geom_type[geom] == self._mujoco.mjtGeom.mjGEOM_BOX and model.geom_group[geom] < 3
        ]
        top_geom = max(boxes, key=lambda geom: data.geom_xpos[geom][2] + model.geom_size[geom][2])
        centre, half = data.geom_xpos[top_geom], model.geom_size[top_geom]
        top = float(centre[2] + half[2])
        inset = 0.03  # inside the retaining walls
        robot = _subtree(model, "base")
        background = np.zeros(model.ngeom, dtype=bool)
        for ids in surfaces.values():
            background[ids] = True
        fixtures = np.flatnonzero(
            ~robot[model.geom_bodyid] & ~background & (model.geom_group < 3) & (model.geom_rgba[:, 3] > 0)
        )
        fixtures = fixtures[data.geom_xpos[fixtures][:, 2] > top - 0.05]
        radius = model.geom_rbound[fixtures][:, None]
        raw = env._get_curr_obs_combined_no_goal()  # hand [0:3], object [4:7]; _get_obs shifts its stack
        task_points = [
            raw[0:3],
            raw[4:7],
            np.asarray(env._target_pos, dtype=np.float64),
            *(data.geom_xpos[fixtures] - radius),
            *(data.geom_xpos[fixtures] + radius),
        ]
        arm = data.xpos[robot & (data.xpos[:, 2] > top - 0.05)]  # the arm's links above the table
        pieces = [np.array([*arm, raw[0:3]]), np.array(task_points)]
        position, axes, tan_half = camera_frame(model, data, self.camera)
        return SceneLayout(
            camera_position=position,
            camera_axes=axes,
            tan_half_fovy=tan_half,
            surfaces=surfaces,
            table=(
                float(centre[0] - half[0] + inset),
                float(centre[0] + half[0] - inset),
                float(centre[1] - half[1] + inset),
                float(centre[1] + half[1] - inset),
                top,
            ),
            workspace=tuple(workspace_points(piece, WORKSPACE_MARGIN, top, top + WORKSPACE_HEIGHT) for piece in pieces),
        )

    def step(self, action: np.ndarray, substeps: int = 1, evaluate: bool = True) -> tuple[Observation, dict | None]:
        """Apply one action (xyz mocap delta in [-1, 1] x 0.01 m, gripper effort) for ``substeps``
        MetaWorld steps; the observation and info are those of the last one.

        The first ``substeps - 1`` run only what ``env.step`` does to the physics (mocap action,
        ``frame_skip`` simulation steps, path length, site positions), not its observation and
        reward computation: the same state, about 5x cheaper per step (tested equal).
        ``evaluate=False`` also skips the last step's reward and success (info None; ``evaluate``
        gives them later): collection needs them only on the steps it stores.
        """
        action = np.asarray(action, dtype=np.float32)
        env = self.env
        self._advance_physics(action, substeps - 1)
        if evaluate:
            raw, _reward, _terminated, _truncated, info = env.step(action)
            return Observation.from_env(env, raw), info
        self._advance_physics(action)
        if env._did_see_sim_exception:  # as env.step: the last stable observation
            return Observation.from_env(env, env._last_stable_obs), None
        self._mujoco.mj_forward(env.model, env.data)
        space = env.sawyer_observation_space
        env._last_stable_obs = np.clip(env._get_obs(), a_max=space.high, a_min=space.low, dtype=np.float64)
        return Observation.from_env(env, env._last_stable_obs), None

    def evaluate(self, observation: Observation, action: np.ndarray) -> dict:
        """The info ``step(action)`` would have returned for ``observation`` (MetaWorld's success)."""
        if self.env._did_see_sim_exception:
            return {"success": False}
        return self.env.evaluate_state(observation.raw, np.asarray(action, dtype=np.float32))[1]

    def _advance_physics(self, action: np.ndarray, count: int = 1) -> None:
        """What ``env.step`` does to the physics, ``count`` times with the same action: mocap action,
        simulation, path length, sites. The same operations in the same order as MetaWorld's
        ``set_xyz_action`` and gymnasium's ``do_simulation`` (bit-identical state, tested), with the
        action's clip and scale, the names' lookups and the checks done once instead of per step."""
        env = self.env
        if count < 1:
            return
        mujoco, model, data = self._mujoco, env.model, env.data
        delta = (np.clip(action[:3], -1, 1) * env.action_scale)[None]
        ctrl = np.array([action[-1], -action[-1]])
        quat = np.array([1, 0, 1, 0])
        sites = [(model.site(name).id, position[:3]) for name, position in env._target_site_config]
        for _ in range(count):
            mocap = data.mocap_pos + delta
            mocap[0, :] = np.clip(mocap[0, :], env.mocap_low, env.mocap_high)
            data.mocap_pos = mocap
            data.mocap_quat = quat
            if env.curr_path_length >= env.max_path_length:
                raise ValueError("You must reset the env manually once truncate==True")
            data.ctrl[:] = ctrl
            mujoco.mj_step(model, data, nstep=env.frame_skip)
            mujoco.mj_rnePostConstraint(model, data)  # as gymnasium's do_simulation
            env.curr_path_length += 1
            for site, position in sites:
                data.site_xpos[site] = position

    def controller_action(self, command: np.ndarray) -> np.ndarray:
        """The controller's per-axis command -> MetaWorld's action: xyz clipped to [-1, 1], the
        gripper held closed (+1: needed for drawer-open; the paper leaves the gripper unspecified)."""
        return np.append(np.clip(command, -1.0, 1.0), 1.0)

    def _render_model(self):
        """The model the renderer draws: MetaWorld's, or with a view or ``mesh_cell`` a copy of it
        (FrustumCull rewrites its geom groups; ``simplified_meshes`` its faces)."""
        model = self.env.model
        if self.mesh_cell > 0:
            return simplified_meshes(model, self.mesh_cell)
        return copy.copy(model) if self.view is not None else model

    def open_renderer(self) -> None:
        """Create the offscreen renderer (raises RenderBackendError, with the fix, when GL is missing)."""
        if self._renderer is None:
            self._renderer = fast_renderer(self._render_model(), self.view.size if self.view else self.image_size)

    def render(self, out: np.ndarray | None = None) -> np.ndarray:
        """The camera image as uint8 (H, W, 3): what the collector stores and the controller sees;
        with a ``view``, only the model's view of it, rendered at the model's input size.

        ``out``: a C-contiguous (H, W, 3) uint8 array to write the image into (a row of the
        lockstep batch), saving a copy.
        """
        self.open_renderer()
        self._prepare_scene(self._renderer)
        image = self._renderer.render()
        if self._flip:
            image = image[::-1, ::-1]
        if self.appearance is not None and self.appearance.config.corrupts_images:
            image = self.appearance.corrupt(image)
        if out is None:
            return np.ascontiguousarray(image)
        out[...] = image
        return out

    def updated_scene(self, part: str = "all"):
        """MuJoCo's scene (``mjvScene``) of the current state, prepared as ``render`` draws it, for a
        renderer that draws the scenes of several trials at once (``clipft.sim.lockstep_render``):
        this scene then opens no GL context of its own.

        ``part`` (a view of a fixed camera only): "fixed", only the world-fixed geoms
        (``world_fixed_geoms``) and no sites; "moving", everything else. A renderer draws the fixed
        part once and only the moving part each frame (``clipft.sim.lockstep_render``).
        """
        if part not in ("all", "fixed", "moving"):
            raise ValueError(f"unknown scene part {part!r}; parts: all, fixed, moving")
        scene_only = self._scene_half()
        self._prepare_scene(scene_only, part)
        return scene_only.scene

    @property
    def fixed_view(self) -> bool:
        """Whether this scene renders a view of a fixed camera (set up by its first frame): only
        such a scene draws its parts (``updated_scene``)."""
        return self._cull is not None

    @property
    def fixed_geoms(self) -> np.ndarray:
        """The world-fixed geoms of the rendered model, a mask (``world_fixed_geoms``)."""
        if self._fixed_geoms is None:
            self._fixed_geoms = world_fixed_geoms(self.scene_model)
        return self._fixed_geoms

    @property
    def flipped(self) -> bool:
        """Whether this camera's stored image is MuJoCo's rotated 180 degrees (the corner cameras)."""
        return self._flip

    @property
    def scene_model(self):
        """The model that ``updated_scene`` draws (a renderer of several scenes builds its context from it)."""
        return self._scene_half().model

    def _scene_half(self) -> SceneOnly:
        """The scene half of a renderer, made on first use (``updated_scene``)."""
        if self._scene_only is None:
            self._scene_only = SceneOnly(self._render_model())
        return self._scene_only

    def _prepare_scene(self, renderer, part: str = "all") -> None:
        """Update ``renderer``'s scene (a ``mujoco.Renderer`` or ``SceneOnly``) to the current state:
        geoms outside a view culled, the frustum narrowed to it; ``part``: as ``updated_scene``."""
        if self.perturbation is not None and self.appearance is None:
            raise RuntimeError("a perturbed scene renders only after perturb(seed), once per reset")
        if self._cull is None and self._box is not None and self._fixed_camera:
            self._update_scene(renderer)  # the view's frustum, read once: the camera does not move
            self._cull = FrustumCull(renderer.model, renderer.scene)
        if self._cull is not None:
            self._cull.apply(self.env.data)
        if part != "all":
            if self._cull is None:
                raise ValueError("only a view of a fixed camera draws its parts; this scene draws all of it")
            fixed = self.fixed_geoms
            renderer.model.geom_group[fixed if part == "moving" else ~fixed] = HIDDEN_GEOM_GROUP
        self._update_scene(renderer, sites=part != "fixed", distractors=part != "moving")

    def _update_scene(self, renderer, sites: bool = True, distractors: bool = True) -> None:
        """MuJoCo's scene of the current state from this camera, perturbed (``appearance``: the
        distractors, which stand still, only with ``distractors``), narrowed to the view if there is one."""
        if sites:
            renderer.update_scene(self.env.data, camera=self.camera)
        else:
            renderer.update_scene(self.env.data, camera=self.camera, sites=False)
        if self.appearance is not None:
            self.appearance.apply(renderer.scene, distractors=distractors)
        if self._box is not None:
            narrow_frustum(renderer.scene, self._box)

    def success_distance(self, observation: Observation) -> float:
        """Handle-to-target distance along the handle's motion (the paper's success rule)."""
        offset = observation.target_position - observation.object_position
        return self.task.success_distance_of(tuple(float(value) for value in offset))

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self.env.close()
