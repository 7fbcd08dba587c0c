"""``clipft calibrate`` (the camera's pose from reference markers) and ``clipft goal`` (the object's
goal position, captured by placing the object there), both from one image of the fixed camera.

Inputs are files a lab has: a photo (PNG/JPEG) from the camera, its intrinsics (JSON with fx, fy,
cx, cy and optional distortion, e.g. from OpenCV's calibrateCamera; or just --fovy), and the
reference markers' table positions (YAML/JSON list of {id, x, y, size}). ``--sim`` renders the
box-rearrangement twin with markers instead of reading a photo (a rehearsal of the procedure).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clipft.robots.fiducial import (
    CameraIntrinsics,
    FiducialError,
    MarkerPositionSource,
    ReferenceMarker,
    TableFrame,
    calibrate,
)


def _image(path: str) -> np.ndarray:
    from PIL import Image

    if not Path(path).is_file():
        raise FiducialError(f"--image {path} does not exist")
    return np.asarray(Image.open(path).convert("RGB"))


def _sim_view(image_size: int, variation: int = 0, at_goal: bool = False):
    """The marked box twin's camera image, its intrinsics and its reference markers."""
    from clipft.sim.metaworld_scene import Variation
    from clipft.sim.rearrange import MARKER_BLACK, MARKER_TILE, REFERENCE_MARKERS, RearrangeScene
    from clipft.tasks import REARRANGE_TASKS

    scene = RearrangeScene(REARRANGE_TASKS["box-rearrangement"], image_size=image_size, markers=True)
    try:
        scene.reset(Variation(0, variation))
        if at_goal:  # the object placed at its goal, as a person would before `clipft goal`
            scene.place_object(scene.goal)
        image = scene.render()
        intrinsics = CameraIntrinsics.from_fovy(float(scene.model.cam(scene.camera).fovy[0]), image_size, image_size)
        references = [ReferenceMarker(i, x, y, MARKER_TILE * MARKER_BLACK) for i, (x, y) in REFERENCE_MARKERS.items()]
        return image, intrinsics, references, scene.goal
    finally:
        scene.close()


def _references(path: str) -> list[ReferenceMarker]:
    import yaml

    if not Path(path).is_file():
        raise FiducialError(f"--references {path} does not exist")
    entries = yaml.safe_load(Path(path).read_text())
    try:
        return [ReferenceMarker(**entry) for entry in entries]
    except TypeError as error:
        raise FiducialError(
            f"--references {path}: a list of {{id, x, y, size[, z]}} (metres) is expected ({error})"
        ) from error


def _intrinsics(args: CalibrateConfig, image: np.ndarray) -> CameraIntrinsics:
    if args.intrinsics:
        if not Path(args.intrinsics).is_file():
            raise FiducialError(f"--intrinsics {args.intrinsics} does not exist")
        return CameraIntrinsics(**json.loads(Path(args.intrinsics).read_text()))
    if args.fovy:
        return CameraIntrinsics.from_fovy(args.fovy, image.shape[1], image.shape[0])
    raise FiducialError("give the camera's --intrinsics JSON (fx, fy, cx, cy, distortion) or its vertical --fovy")


@dataclass
class CalibrateConfig:
    """The camera's pose in the table frame from reference markers in one photo of the fixed camera.

    Example: clipft calibrate --image photo.png --intrinsics camera.json --references markers.yaml
    """

    image: str | None = None
    """A photo from the fixed camera showing the reference markers."""
    intrinsics: str | None = None
    """JSON with fx, fy, cx, cy[, distortion] (pixels)."""
    fovy: float | None = None
    """Vertical field of view (degrees), for a distortion-free camera."""
    references: str | None = None
    """YAML/JSON list of {id, x, y, size[, z]}: the markers' table positions (m)."""
    sim: bool = False
    """Calibrate on the box-rearrangement twin's camera instead."""
    image_size: int = 640
    """With --sim: rendered image size."""
    output: str = "outputs/calibration/table.json"
    """Where the calibration is saved."""
    check: int = 0
    """With --sim: measure marker positions on this many twin scenes afterwards."""


def calibrate_command(args: CalibrateConfig) -> int:
    """``clipft calibrate``: calibrate, save the table frame, print the camera's position."""
    if args.check and not args.sim:
        raise FiducialError("--check needs --sim (ground truth comes from the simulated twin)")
    if args.sim:
        image, intrinsics, references, _goal = _sim_view(args.image_size)
    else:
        if not args.image or not args.references:
            raise FiducialError("give --image and --references (or --sim)")
        image = _image(args.image)
        intrinsics, references = _intrinsics(args, image), _references(args.references)
    frame = calibrate(image, intrinsics, references)
    path = frame.save(args.output)
    centre = frame.camera_centre()
    print(
        f"camera at ({centre[0]:.3f}, {centre[1]:.3f}, {centre[2]:.3f}) m in the table frame, reprojection error "
        f"{frame.reprojection_error_px:.2f} px; saved {path}"
    )
    if args.check:
        errors = check_positions(frame, args.check, args.image_size)
        for name, values in errors.items():
            print(
                f"  {name}: {1000 * np.mean(values):.2f} mm mean, {1000 * np.max(values):.2f} mm max "
                f"over {len(values)} marker positions in {args.check} scenes"
            )
    return 0


def check_positions(frame: TableFrame, scenes: int, image_size: int) -> dict[str, list[float]]:
    """x/y errors of both boxes' marker positions against the twin's truth: the calibrated ray-plane
    method and, for comparison, the table-plane homography (which ignores the 5 cm box height)."""
    from clipft.robots.fiducial import detect_markers, homography_position, marker_position
    from clipft.sim.metaworld_scene import Variation
    from clipft.sim.rearrange import BOX_HALF, RED_MARKER, YELLOW_MARKER, RearrangeScene
    from clipft.tasks import REARRANGE_TASKS

    errors: dict[str, list[float]] = {"calibrated camera pose + plane at the marker's height": [], "homography": []}
    scene = RearrangeScene(REARRANGE_TASKS["box-rearrangement"], image_size=image_size, markers=True)
    try:
        for index in range(scenes):
            observation = scene.reset(Variation(1, index))
            image = scene.render()
            seen = detect_markers(image)
            for marker_id, truth in ((RED_MARKER, observation.object_position), (YELLOW_MARKER, scene.obstacle)):
                if marker_id in seen:
                    position = marker_position(frame, seen[marker_id], 2 * BOX_HALF)
                    flat = homography_position(frame, image, seen[marker_id])
                    errors["calibrated camera pose + plane at the marker's height"].append(
                        float(np.linalg.norm((position - truth)[:2]))
                    )
                    errors["homography"].append(float(np.linalg.norm((flat - truth)[:2])))
    finally:
        scene.close()
    return errors


@dataclass
class GoalConfig:
    """Capture the goal: place the object at its goal, then read its marker.

    Example: clipft goal --image at-goal.png --marker-id 0 --marker-height 0.05
    """

    calibration: str = "outputs/calibration/table.json"
    """The camera calibration written by `clipft calibrate`."""
    image: str | None = None
    """A photo with the object's marker at the goal."""
    marker_id: int = 0
    """The object's marker id."""
    marker_height: float = 0.05
    """Height (m) of the marker above the table."""
    sim: bool = False
    """Use the box twin with the red box placed at its goal."""
    image_size: int = 640
    """With --sim: rendered image size."""
    output: str = "outputs/calibration/goal.json"
    """Where the goal position is saved."""


def goal_command(args: GoalConfig) -> int:
    """``clipft goal``: the object's marker position at its goal, saved for `clipft run --goal-file`."""
    frame = TableFrame.load(args.calibration)
    truth = None
    if args.sim:
        image, _intr, _refs, truth = _sim_view(args.image_size, at_goal=True)
    elif args.image:
        image = _image(args.image)
    else:
        raise FiducialError("give --image (or --sim)")
    position = MarkerPositionSource(frame, {args.marker_id: args.marker_height}).position(image, args.marker_id)
    output = Path(args.output)
    output.parent.mkdir(parents=True, exist_ok=True)
    record = {
        "position": [float(value) for value in position],
        "marker_id": args.marker_id,
        "calibration": args.calibration,
    }
    partial = output.with_name(output.name + ".partial")
    partial.write_text(json.dumps(record, indent=2) + "\n")
    partial.replace(output)
    text = f"goal ({position[0]:.4f}, {position[1]:.4f}, {position[2]:.4f}) m saved to {output}"
    if truth is not None:
        text += f"; the twin's true goal is {1000 * np.linalg.norm(position[:2] - truth[:2]):.1f} mm away"
    print(text)
    return 0
