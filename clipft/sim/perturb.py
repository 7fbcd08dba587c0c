"""Perturbations of what the camera sees: its pose, the light, the surfaces' colours, distractor objects,
and a real camera's image corruptions (sensor noise, blur, JPEG).

One trial (``clipft eval``) or rollout (``clipft collect``) draws one perturbation from its own seed
(``sample_perturbation``), so every column of a trial sees the same scene whatever its batch or worker.
Each kind draws from a stream of its own and its draws do not depend on the level (only their size
does), so turning a kind on or up leaves the others' draws as they were. Everything is visual: the
scene perturbations edit MuJoCo's ``mjvScene`` after ``mjv_updateScene`` (the camera's GL pose, the
lights, the geoms' colours, added visual-only geoms), never the model or the physics, and the image
corruptions edit the rendered uint8 image. With every kind off nothing is drawn or changed.
"""

from __future__ import annotations

import colorsys
import io
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from clipft.errors import ConfigError

Level = Literal["off", "low", "middle", "high"]
LEVELS = ("off", "low", "middle", "high")

CAMERA_LEVELS = {"low": (0.01, 1.5), "middle": (0.02, 3.0), "high": (0.04, 6.0)}
"""Camera: (translation in m, rotation in degrees), each in a random direction about the camera's centre."""
LIGHT_LEVELS = {"low": (0.15, 10.0, 0.1), "middle": (0.3, 20.0, 0.2), "high": (0.5, 40.0, 0.3)}
"""Light: (intensity change, a random sign: x (1 +- it); direction rotated by degrees; colour tint, the
largest change of a channel's factor)."""
COLOUR_LEVELS = {"low": 0.15, "middle": 0.3, "high": 0.6}
"""Surfaces (table, floor, walls): the weight of a random colour mixed into each one's colour."""
DISTRACTOR_LEVELS = {"low": (1, 0.015), "middle": (1, 0.03), "high": (3, 0.03)}
"""Distractors: (count, half size in m) of the objects placed in view, off the task's workspace."""
NOISE_LEVELS = {"low": 2.0, "middle": 5.0, "high": 10.0}
"""Sensor noise: standard deviation in grey levels (0-255) of Gaussian noise, new in every frame."""
BLUR_LEVELS = {"low": 0.5, "middle": 1.0, "high": 2.0}
"""Blur: standard deviation in pixels of a Gaussian blur of the rendered image."""
JPEG_LEVELS = {"low": 90, "middle": 70, "high": 40}
"""JPEG: the quality the image is compressed at and decoded from."""

KINDS = ("camera", "light", "colours", "distractors", "noise", "blur", "jpeg")
IMAGE_KINDS = ("noise", "blur", "jpeg")
DISTRACTOR_TRIES = 200
"""Random table positions tried for each distractor before it is left out."""
IN_VIEW_MARGIN = 0.05
"""A distractor must project at least this share of the image side inside the image's edges."""


@dataclass
class PerturbationConfig:
    """What the camera sees, perturbed per trial (eval) or per rollout (collect): off, low, middle or high.

    All off (the default): the images are exactly the unperturbed ones. The levels' values are in
    docs/eval.md (and ``clipft.sim.perturb``'s ``*_LEVELS``)."""

    camera: Level = "off"
    """Camera pose: moved 1 / 2 / 4 cm and turned 1.5 / 3 / 6 degrees, each in a random direction."""
    light: Level = "off"
    """Lights: intensity x (1 +- 0.15 / 0.3 / 0.5), direction turned 10 / 20 / 40 degrees, colour tinted up to 0.1 / 0.2 / 0.3."""
    colours: Level = "off"
    """Table, floor and walls: a random colour each, mixed in at weight 0.15 / 0.3 / 0.6."""
    distractors: Level = "off"
    """Visual-only objects on the table, in view and off the task's workspace: 1 of 1.5 cm, 1 of 3 cm, 3 of 3 cm (half size)."""
    noise: Level = "off"
    """Sensor noise: Gaussian, 2 / 5 / 10 grey levels, new in every frame."""
    blur: Level = "off"
    """Gaussian blur of 0.5 / 1 / 2 pixels."""
    jpeg: Level = "off"
    """JPEG compression at quality 90 / 70 / 40."""

    def validate(self, where: str = "perturbation") -> None:
        """Every kind is one of the levels; one line naming the field and the accepted levels."""
        for name in KINDS:
            value = getattr(self, name)
            if value not in LEVELS:
                raise ConfigError(f"{where}.{name} must be one of {', '.join(LEVELS)}, got {value!r}")

    @property
    def active(self) -> bool:
        """Whether any kind is on."""
        return any(getattr(self, name) != "off" for name in KINDS)

    @property
    def corrupts_images(self) -> bool:
        """Whether a kind that edits the rendered image (noise, blur, JPEG) is on."""
        return any(getattr(self, name) != "off" for name in IMAGE_KINDS)

    def describe(self) -> str:
        """The kinds that are on, e.g. 'camera middle, jpeg high'; 'none' when all are off."""
        return ", ".join(f"{name} {getattr(self, name)}" for name in KINDS if getattr(self, name) != "off") or "none"

    def flags(self, prefix: str = "--perturbation.") -> str:
        """The command-line flags that set the kinds that are on (for a card's reproduce line)."""
        return "".join(f" {prefix}{name} {getattr(self, name)}" for name in KINDS if getattr(self, name) != "off")


@dataclass(frozen=True)
class SceneLayout:
    """What a scene tells the sampler: its fixed camera, its surfaces, where distractors may stand and
    what they must not hide."""

    camera_position: np.ndarray
    """(3,) the fixed camera's position in the world."""
    camera_axes: np.ndarray
    """(3, 3) its axes as columns (x right, y up, z backwards: it looks along -z)."""
    tan_half_fovy: float
    """tan of half its vertical field of view (the images are square)."""
    surfaces: dict[str, np.ndarray]
    """Geom ids of each surface whose colour changes (table, floor, walls)."""
    table: tuple[float, float, float, float, float]
    """(x0, x1, y0, y1, z): the rectangle distractors may stand on, and its height."""
    workspace: tuple[np.ndarray, ...]
    """The space the task uses, as convex pieces, each given by points (N, 3) whose hull it is (the robot;
    the object, its goal and the fixtures; grown by a margin, up from the table: ``workspace_points``):
    distractors stand outside every piece and hide none of it in the camera's image."""
    object_scale: float = 1.0
    """Multiplies the distractors' sizes (a room-size scene: larger objects)."""


@dataclass(frozen=True)
class Distractor:
    """One visual-only object: a MuJoCo geom type, its size, pose and colour."""

    type: int
    """``mjtGeom``: box, sphere or cylinder."""
    size: np.ndarray
    """(3,) MuJoCo's size parameters of that type (half sizes, radius, half height), m."""
    position: np.ndarray
    """(3,) its centre, m."""
    rotation: np.ndarray
    """(3, 3) its orientation."""
    rgba: np.ndarray
    """(4,) its colour."""


@dataclass
class TrialPerturbation:
    """One trial's drawn perturbation: applied to each updated ``mjvScene`` (``apply``) and each rendered
    image (``corrupt``). Its noise stream advances with every frame."""

    config: PerturbationConfig
    """The levels it was drawn at."""
    camera_shift: np.ndarray | None = None
    """(3,) m the camera moves (None: camera off)."""
    camera_rotation: np.ndarray | None = None
    """(3, 3) its turn about its centre, in world axes."""
    camera_angle: float = 0.0
    """That turn's angle, degrees."""
    light_scale: float = 1.0
    """Every light's intensity factor."""
    light_rotation: np.ndarray | None = None
    """(3, 3) the turn of every light's direction (None: light off)."""
    light_angle: float = 0.0
    """That turn's angle, degrees."""
    light_tint: np.ndarray | None = None
    """(3,) the lights' colour factors."""
    surface_colours: dict[str, tuple[np.ndarray, np.ndarray, float]] = field(default_factory=dict)
    """Surface name -> (geom ids, the colour mixed in, its weight)."""
    distractors: list[Distractor] = field(default_factory=list)
    """The objects placed."""
    distractors_wanted: int = 0
    """How many the level asks for (fewer are placed where the free table is too small)."""
    noise_sigma: float = 0.0
    """Sensor noise, grey levels (0: off)."""
    blur_sigma: float = 0.0
    """Blur, pixels (0: off)."""
    jpeg_quality: int = 0
    """JPEG quality (0: off)."""
    noise_rng: np.random.Generator | None = None
    """The trial's noise stream, advanced by every frame."""

    def apply(self, scene, distractors: bool = True) -> None:
        """Edit an updated ``mjvScene``: the camera's GL pose (about its centre), the lights, the surfaces'
        colours and, with ``distractors``, the distractor geoms appended (a frame's moving part leaves them
        to its fixed part)."""
        if self.camera_shift is not None:
            _move_cameras(scene, self.camera_rotation, self.camera_shift)
        if self.light_rotation is not None:
            tint = self.light_scale * self.light_tint
            for number in range(scene.nlight):
                light = scene.lights[number]
                light.dir = self.light_rotation @ np.asarray(light.dir, dtype=np.float64)
                for name in ("ambient", "diffuse", "specular"):
                    setattr(light, name, np.clip(np.asarray(getattr(light, name)) * tint, 0.0, 1.0))
        if self.surface_colours:
            _colour_surfaces(scene, self.surface_colours)
        if distractors:
            _add_distractors(scene, self.distractors)

    def corrupt(self, image: np.ndarray) -> np.ndarray:
        """The image as a real camera would deliver it: blurred (optics), noisy (sensor), JPEG-compressed,
        in that order; the image itself when none of them is on."""
        if self.blur_sigma:
            import cv2

            image = cv2.GaussianBlur(image, (0, 0), sigmaX=self.blur_sigma, borderType=cv2.BORDER_REFLECT)
        if self.noise_sigma:
            noisy = image.astype(np.float32) + self.noise_rng.normal(0.0, self.noise_sigma, image.shape)
            image = np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
        if self.jpeg_quality:
            from PIL import Image

            buffer = io.BytesIO()
            Image.fromarray(np.ascontiguousarray(image)).save(buffer, format="JPEG", quality=self.jpeg_quality)
            image = np.asarray(Image.open(buffer).convert("RGB"))
        return np.ascontiguousarray(image)

    def summary(self) -> dict:
        """What was drawn, for the trial's record: the kinds that are on and their values."""
        summary: dict = {
            "levels": {name: getattr(self.config, name) for name in KINDS if getattr(self.config, name) != "off"}
        }
        if self.camera_shift is not None:
            summary["camera_shift_m"] = [round(float(value), 5) for value in self.camera_shift]
            summary["camera_rotation_axis"] = [round(float(value), 4) for value in _rotation_axis(self.camera_rotation)]
            summary["camera_rotation_deg"] = self.camera_angle
        if self.light_rotation is not None:
            summary["light_scale"] = round(self.light_scale, 4)
            summary["light_rotation_deg"] = self.light_angle
            summary["light_tint"] = [round(float(value), 4) for value in self.light_tint]
        if self.surface_colours:
            summary["surface_colours"] = {
                name: [round(float(value), 4) for value in colour]
                for name, (_, colour, _) in self.surface_colours.items()
            }
            summary["colour_weight"] = next(iter(self.surface_colours.values()))[2]
        if self.config.distractors != "off":
            summary["distractors"] = [
                [round(float(value), 4) for value in (*item.position[:2], item.size[0])] for item in self.distractors
            ]
            summary["distractors_wanted"] = self.distractors_wanted
        for name, value in (("noise_sigma", self.noise_sigma), ("blur_sigma", self.blur_sigma)):
            if value:
                summary[name] = value
        if self.jpeg_quality:
            summary["jpeg_quality"] = self.jpeg_quality
        return summary


def sample_perturbation(config: PerturbationConfig, seed: Sequence[int], layout: SceneLayout) -> TrialPerturbation:
    """Draw one trial's perturbation from ``seed`` (a trial's or rollout's seed sequence). Each kind has
    its own stream (``seed`` + the kind's number) and draws directions and colours whatever its level."""
    seed = [int(value) for value in seed]

    def stream(kind: str) -> np.random.Generator:
        return np.random.default_rng([*seed, KINDS.index(kind)])

    drawn = TrialPerturbation(config)
    camera_position, camera_axes = layout.camera_position, layout.camera_axes
    if config.camera != "off":
        rng = stream("camera")
        distance, degrees = CAMERA_LEVELS[config.camera]
        direction, axis = _unit_vector(rng), _unit_vector(rng)
        drawn.camera_shift = distance * direction
        drawn.camera_rotation = _rotation(axis, np.radians(degrees))
        drawn.camera_angle = degrees
        camera_position = camera_position + drawn.camera_shift
        camera_axes = drawn.camera_rotation @ camera_axes
    if config.light != "off":
        rng = stream("light")
        change, degrees, tint = LIGHT_LEVELS[config.light]
        sign = 1.0 if rng.random() < 0.5 else -1.0
        axis = _unit_vector(rng)
        hue = rng.normal(size=3)
        hue -= hue.mean()
        hue /= np.linalg.norm(hue)
        drawn.light_scale = 1.0 + sign * change
        drawn.light_rotation = _rotation(axis, np.radians(degrees))
        drawn.light_angle = degrees
        drawn.light_tint = 1.0 + tint * hue
    if config.colours != "off":
        rng = stream("colours")
        weight = COLOUR_LEVELS[config.colours]
        for name in sorted(layout.surfaces):
            colour = rng.random(3)
            if len(layout.surfaces[name]):
                drawn.surface_colours[name] = (np.asarray(layout.surfaces[name]), colour, weight)
    if config.distractors != "off":
        count, half_size = DISTRACTOR_LEVELS[config.distractors]
        drawn.distractors_wanted = count
        drawn.distractors = _place_distractors(
            stream("distractors"), count, half_size * layout.object_scale, layout, camera_position, camera_axes
        )
    if config.noise != "off":
        drawn.noise_sigma = NOISE_LEVELS[config.noise]
        drawn.noise_rng = stream("noise")
    if config.blur != "off":
        drawn.blur_sigma = BLUR_LEVELS[config.blur]
    if config.jpeg != "off":
        drawn.jpeg_quality = JPEG_LEVELS[config.jpeg]
    return drawn


# ----------------------------------------------------------------------------- geometry


def _unit_vector(rng: np.random.Generator) -> np.ndarray:
    vector = rng.normal(size=3)
    return vector / np.linalg.norm(vector)


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' rotation matrix of ``angle`` radians about the unit ``axis``."""
    x, y, z = axis
    cross = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(angle) * cross + (1.0 - np.cos(angle)) * cross @ cross


def _rotation_axis(rotation: np.ndarray) -> np.ndarray:
    axis = np.array([rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0], rotation[1, 0] - rotation[0, 1]])
    norm = np.linalg.norm(axis)
    return axis / norm if norm else axis


def _move_cameras(scene, rotation: np.ndarray, shift: np.ndarray) -> None:
    """Turn the scene's two GL cameras (a stereo pair; a mono image is drawn from their average) about
    their mean position and move them: the fixed camera's pose, perturbed."""
    cameras = [scene.camera[0], scene.camera[1]]
    centre = np.mean([np.asarray(camera.pos, dtype=np.float64) for camera in cameras], axis=0)
    for camera in cameras:
        camera.pos = centre + rotation @ (np.asarray(camera.pos, dtype=np.float64) - centre) + shift
        camera.forward = rotation @ np.asarray(camera.forward, dtype=np.float64)
        camera.up = rotation @ np.asarray(camera.up, dtype=np.float64)


def _colour_surfaces(scene, surfaces: dict[str, tuple[np.ndarray, np.ndarray, float]]) -> None:
    import mujoco

    mix = {}
    for ids, colour, weight in surfaces.values():
        for geom in ids:
            mix[int(geom)] = (colour, weight)
    geom_type = int(mujoco.mjtObj.mjOBJ_GEOM)
    for number in range(scene.ngeom):
        geom = scene.geoms[number]
        if geom.objtype == geom_type and geom.objid in mix:
            colour, weight = mix[geom.objid]
            rgba = np.asarray(geom.rgba, dtype=np.float64)
            rgba[:3] = (1.0 - weight) * rgba[:3] + weight * colour
            geom.rgba = rgba.astype(np.float32)


def _add_distractors(scene, distractors: list[Distractor]) -> None:
    import mujoco

    for item in distractors:
        if scene.ngeom >= scene.maxgeom:
            raise RuntimeError(f"the mjvScene holds at most {scene.maxgeom} geoms; no room for a distractor")
        mujoco.mjv_initGeom(
            scene.geoms[scene.ngeom],
            item.type,
            item.size,
            item.position,
            item.rotation.reshape(-1),
            item.rgba.astype(np.float32),
        )
        scene.ngeom += 1


def _project(points: np.ndarray, position: np.ndarray, axes: np.ndarray, tan_half: float) -> np.ndarray | None:
    """Points (N, 3) in the camera's normalised image coordinates ((N, 2), -1..1 across the image), or
    None when one lies behind the camera."""
    local = (np.asarray(points, dtype=np.float64) - position) @ axes
    depth = -local[:, 2]
    if np.any(depth <= 1e-3):
        return None
    return local[:, :2] / (depth[:, None] * tan_half)


def _box_corners(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    return np.array(
        [[x, y, z] for x in (lower[0], upper[0]) for y in (lower[1], upper[1]) for z in (lower[2], upper[2])]
    )


def _convex_hull(points: np.ndarray) -> np.ndarray:
    """The convex hull of 2-D points, counter-clockwise (Andrew's monotone chain)."""
    ordered = sorted(map(tuple, np.asarray(points, dtype=np.float64)))

    def half(sequence):
        chain: list = []
        for point in sequence:
            while len(chain) >= 2 and np.cross(np.subtract(chain[-1], chain[-2]), np.subtract(point, chain[-2])) <= 0:
                chain.pop()
            chain.append(point)
        return chain[:-1]

    return np.array(half(ordered) + half(reversed(ordered)))


def _hulls_overlap(first: np.ndarray, second: np.ndarray) -> bool:
    """Whether two convex polygons intersect (separating-axis test on their edges' normals)."""
    for polygon in (first, second):
        edges = np.roll(polygon, -1, axis=0) - polygon
        for normal in np.stack([-edges[:, 1], edges[:, 0]], axis=1):
            a, b = first @ normal, second @ normal
            if a.max() < b.min() or b.max() < a.min():
                return False
    return True


def _place_distractors(
    rng: np.random.Generator,
    count: int,
    half_size: float,
    layout: SceneLayout,
    camera_position: np.ndarray,
    camera_axes: np.ndarray,
) -> list[Distractor]:
    """Up to ``count`` objects standing on the table, each wholly in view and hiding no part of the
    workspace box in the (perturbed) camera's image, off the workspace and each other; a distractor that
    finds no such place in ``DISTRACTOR_TRIES`` tries is left out (the record says how many stand)."""
    import mujoco

    shapes = (mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_CYLINDER)
    x0, x1, y0, y1, top = layout.table
    pieces = [_project(piece, camera_position, camera_axes, layout.tan_half_fovy) for piece in layout.workspace]
    if any(piece is None for piece in pieces):
        return []
    image_hulls = [_convex_hull(piece) for piece in pieces]
    footprint_hulls = [_convex_hull(piece[:, :2]) for piece in layout.workspace]
    limit = 1.0 - 2 * IN_VIEW_MARGIN
    placed: list[Distractor] = []
    for _ in range(count):
        for _try in range(DISTRACTOR_TRIES):
            shape = shapes[rng.integers(len(shapes))]
            height = half_size * rng.uniform(0.8, 1.6)
            yaw = rng.uniform(-np.pi, np.pi)
            hue = rng.random()
            x, y = rng.uniform(x0, x1), rng.uniform(y0, y1)
            reach = half_size * np.sqrt(2.0)
            if not (x0 + reach <= x <= x1 - reach and y0 + reach <= y <= y1 - reach):
                continue
            footprint = np.array(
                [[x - reach, y - reach], [x + reach, y - reach], [x + reach, y + reach], [x - reach, y + reach]]
            )
            if any(_hulls_overlap(footprint, hull) for hull in footprint_hulls):
                continue
            if any(
                np.hypot(*(item.position[:2] - (x, y))) < reach + item.size[0] * np.sqrt(2.0) + 0.01 for item in placed
            ):
                continue
            if shape == mujoco.mjtGeom.mjGEOM_SPHERE:
                size, z_half = np.array([half_size, half_size, half_size]), half_size
            elif shape == mujoco.mjtGeom.mjGEOM_CYLINDER:
                size, z_half = np.array([half_size, height, 0.0]), height
            else:
                size, z_half = np.array([half_size, half_size, height]), height
            centre = np.array([x, y, top + z_half])
            corners = _box_corners(centre - (reach, reach, z_half), centre + (reach, reach, z_half))
            projected = _project(corners, camera_position, camera_axes, layout.tan_half_fovy)
            if projected is None or np.abs(projected).max() > limit:
                continue
            outline = _convex_hull(projected)
            if any(_hulls_overlap(outline, hull) for hull in image_hulls):
                continue
            rotation = _rotation(np.array([0.0, 0.0, 1.0]), yaw)
            rgba = np.array([*colorsys.hsv_to_rgb(hue, 0.75, 0.85), 1.0])
            placed.append(Distractor(int(shape), size, centre, rotation, rgba))
            break
    return placed


# ----------------------------------------------------------------------------- scene layouts


def named_geoms(model, geom_names: Sequence[str] = (), body_names: Sequence[str] = ()) -> np.ndarray:
    """Ids of the geoms named ``geom_names`` and of every geom of the bodies named ``body_names``
    (names the model lacks are skipped: not every scene has every surface)."""
    import mujoco

    ids = set()
    for name in geom_names:
        geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        if geom >= 0:
            ids.add(geom)
    for name in body_names:
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        if body >= 0:
            ids.update(int(geom) for geom in np.flatnonzero(model.geom_bodyid == body))
    return np.array(sorted(ids), dtype=np.int64)


def camera_frame(model, data, camera: str) -> tuple[np.ndarray, np.ndarray, float]:
    """A fixed camera's position, axes (columns) and tan(fovy / 2) in ``data``'s state."""
    import mujoco

    index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    return (
        np.array(data.cam_xpos[index], dtype=np.float64),
        np.array(data.cam_xmat[index], dtype=np.float64).reshape(3, 3),
        float(np.tan(np.radians(model.cam_fovy[index]) / 2)),
    )


def workspace_points(points: np.ndarray, margin: float, floor: float, height: float) -> np.ndarray:
    """The corners of a column around each of ``points`` (N, 3): ``margin`` each way in x and y, from
    ``floor`` up to ``height`` (or ``margin`` above the point): their hull is a ``SceneLayout.workspace``."""
    corners = []
    for point in np.asarray(points, dtype=np.float64).reshape(-1, 3):
        upper = max(height, point[2] + margin)
        corners.append(_box_corners(np.array([*(point[:2] - margin), floor]), np.array([*(point[:2] + margin), upper])))
    return np.concatenate(corners)
