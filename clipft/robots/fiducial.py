"""Object positions from fiducial markers (ArUco, OpenCV's ``cv2.aruco``), without motion capture.

The paper measured object positions with an OptiTrack system. clipft reads them from printed
markers seen by the same fixed camera that feeds CLIP:

1. **Calibration** (``clipft calibrate``): reference markers lie flat at known table positions;
   ``solvePnP`` on all their corners gives the camera's pose in the table frame
   (:class:`TableFrame`, saved as JSON).
2. **Position**: the ray through a marker's centre (the intersection of its image diagonals,
   exact under perspective) is intersected with the horizontal plane at the marker's known
   height (a box's top face), giving its x, y in the table frame.

A plane-to-plane homography from the reference markers ignores the marker's height: a marker
5 cm above the table then appears displaced along the viewing ray (``homography_position``
is kept for comparison; the tests measure both).

Marker corners follow OpenCV's order (top-left, top-right, bottom-right, bottom-left of the
marker's own image); a marker lying flat has its 'up' along the table's +y axis.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from clipft.errors import FiducialError
from clipft.sim.markers import DICTIONARY, opencv


@dataclass
class CameraIntrinsics:
    """Pinhole intrinsics (pixels) and OpenCV distortion coefficients of the fixed camera."""

    fx: float
    fy: float
    cx: float
    cy: float
    distortion: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0, 0.0, 0.0])

    @staticmethod
    def from_fovy(fovy_degrees: float, width: int, height: int) -> CameraIntrinsics:
        """A distortion-free camera with vertical field of view ``fovy`` (MuJoCo's camera model)."""
        focal = (height / 2) / np.tan(np.radians(fovy_degrees) / 2)
        return CameraIntrinsics(focal, focal, (width - 1) / 2, (height - 1) / 2)

    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass
class ReferenceMarker:
    """A marker lying flat on the table: its id, centre (m, table frame) and side length (m)."""

    id: int
    x: float
    y: float
    size: float
    z: float = 0.0

    def corners(self) -> np.ndarray:
        """(4, 3) corners in OpenCV's order, the marker's 'up' along +y."""
        half = self.size / 2
        return np.array(
            [
                [self.x - half, self.y + half, self.z],
                [self.x + half, self.y + half, self.z],
                [self.x + half, self.y - half, self.z],
                [self.x - half, self.y - half, self.z],
            ]
        )


@dataclass
class TableFrame:
    """The camera's pose in the table frame (from ``calibrate``) and its intrinsics."""

    intrinsics: CameraIntrinsics
    rotation: list[list[float]]
    """3x3 rotation from table to camera coordinates."""
    translation: list[float]
    """Table origin in camera coordinates (m)."""
    references: list[ReferenceMarker]
    reprojection_error_px: float

    def camera_centre(self) -> np.ndarray:
        rotation = np.asarray(self.rotation)
        return -rotation.T @ np.asarray(self.translation)

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_name(path.name + ".partial")
        partial.write_text(json.dumps(asdict(self), indent=2) + "\n")
        partial.replace(path)
        return path

    @staticmethod
    def load(path: str | Path) -> TableFrame:
        path = Path(path)
        if not path.is_file():
            raise FiducialError(f"no table calibration at {path}; run `clipft calibrate` first")
        raw = json.loads(path.read_text())
        try:
            return TableFrame(
                intrinsics=CameraIntrinsics(**raw["intrinsics"]),
                rotation=raw["rotation"],
                translation=raw["translation"],
                references=[ReferenceMarker(**marker) for marker in raw["references"]],
                reprojection_error_px=raw["reprojection_error_px"],
            )
        except (KeyError, TypeError) as error:
            raise FiducialError(f"{path}: not a clipft table calibration ({error})") from error


def detect_markers(image: np.ndarray) -> dict[int, np.ndarray]:
    """ArUco markers in an RGB (or grey) image: {id: (4, 2) corner pixels}."""
    cv2 = opencv()
    grey = image if image.ndim == 2 else cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2GRAY)
    detector = cv2.aruco.ArucoDetector(
        cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, DICTIONARY)), cv2.aruco.DetectorParameters()
    )
    corners, ids, _rejected = detector.detectMarkers(grey)
    if ids is None:
        return {}
    found = {}
    for marker_id, marker_corners in zip(ids.reshape(-1), corners, strict=True):
        points = marker_corners.reshape(4, 2).astype(np.float64)
        points = cv2.cornerSubPix(
            grey,
            points.astype(np.float32).reshape(-1, 1, 2),
            (3, 3),
            (-1, -1),
            (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 40, 0.01),
        ).reshape(4, 2)
        found[int(marker_id)] = points.astype(np.float64)
    return found


def calibrate(image: np.ndarray, intrinsics: CameraIntrinsics, references: list[ReferenceMarker]) -> TableFrame:
    """The camera pose from the reference markers seen in ``image`` (at least two must be visible)."""
    cv2 = opencv()
    seen = detect_markers(image)
    visible = [marker for marker in references if marker.id in seen]
    if len(visible) < 2:
        raise FiducialError(
            f"calibration needs at least 2 of the reference markers {[m.id for m in references]} in view; "
            f"found {sorted(seen) or 'none'}"
        )
    object_points = np.concatenate([marker.corners() for marker in visible])
    image_points = np.concatenate([seen[marker.id] for marker in visible])
    ok, rvec, tvec = cv2.solvePnP(
        object_points,
        image_points,
        intrinsics.matrix(),
        np.asarray(intrinsics.distortion),
        flags=cv2.SOLVEPNP_ITERATIVE,
    )
    if not ok:
        raise FiducialError("solvePnP found no camera pose for the reference markers")
    projected, _ = cv2.projectPoints(object_points, rvec, tvec, intrinsics.matrix(), np.asarray(intrinsics.distortion))
    error = float(np.linalg.norm(projected.reshape(-1, 2) - image_points, axis=1).mean())
    rotation, _ = cv2.Rodrigues(rvec)
    return TableFrame(intrinsics, rotation.tolist(), tvec.reshape(3).tolist(), references, error)


def marker_centre_pixel(corners: np.ndarray) -> np.ndarray:
    """The image of a square's centre: where its diagonals cross (exact under perspective)."""
    p0, p1, p2, p3 = corners
    d1, d2 = p2 - p0, p3 - p1
    matrix = np.array([d1, -d2]).T
    s, _ = np.linalg.solve(matrix, p1 - p0)
    return p0 + s * d1


def _on_plane(frame: TableFrame, pixels: np.ndarray, height: float) -> np.ndarray:
    """Table-frame points (N, 3) where the viewing rays of ``pixels`` (N, 2) meet the plane z = height."""
    cv2 = opencv()
    intrinsics = frame.intrinsics
    normalised = cv2.undistortPoints(
        np.asarray(pixels, dtype=np.float64).reshape(-1, 1, 2), intrinsics.matrix(), np.asarray(intrinsics.distortion)
    ).reshape(-1, 2)
    rotation = np.asarray(frame.rotation)
    directions = np.column_stack([normalised, np.ones(len(normalised))]) @ rotation  # rays in the table frame
    centre = frame.camera_centre()
    if np.any(np.abs(directions[:, 2]) < 1e-9):
        raise FiducialError("the marker's viewing ray is parallel to the table")
    scale = (height - centre[2]) / directions[:, 2]
    return centre + scale[:, None] * directions


def marker_position(frame: TableFrame, corners: np.ndarray, height: float) -> np.ndarray:
    """x, y, z (table frame) of a marker lying flat at ``height`` from its image corners."""
    return _on_plane(frame, marker_centre_pixel(corners)[None], height)[0]


def marker_yaw(frame: TableFrame, corners: np.ndarray, height: float) -> float:
    """Heading (rad, table frame) of a marker lying flat at ``height``: the direction of its top
    edge (OpenCV's corner 0 to corner 1, and the bottom edge 3 to 2, averaged) on that plane."""
    points = _on_plane(frame, np.asarray(corners)[:4], height)
    edge = (points[1] - points[0]) + (points[2] - points[3])
    return float(np.arctan2(edge[1], edge[0]))


def homography_position(frame: TableFrame, image: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """The table-plane homography estimate (ignores the marker's height; for comparison only)."""
    cv2 = opencv()
    seen = detect_markers(image)
    visible = [marker for marker in frame.references if marker.id in seen]
    source = np.concatenate([seen[marker.id] for marker in visible])
    target = np.concatenate([marker.corners()[:, :2] for marker in visible])
    homography, _ = cv2.findHomography(source, target)
    point = cv2.perspectiveTransform(marker_centre_pixel(corners).reshape(1, 1, 2), homography).reshape(2)
    return np.array([point[0], point[1], 0.0])


@dataclass
class MarkerPositionSource:
    """Positions of marked objects from camera images and a table calibration.

    ``heights``: the height (m) of each tracked marker above the table (a box's top face).
    """

    frame: TableFrame
    heights: dict[int, float]

    def positions(self, image: np.ndarray) -> dict[int, np.ndarray]:
        seen = detect_markers(image)
        return {
            marker_id: marker_position(self.frame, seen[marker_id], height)
            for marker_id, height in self.heights.items()
            if marker_id in seen
        }

    def position(self, image: np.ndarray, marker_id: int) -> np.ndarray:
        found = self.positions(image)
        if marker_id not in found:
            raise FiducialError(f"marker {marker_id} is not in view")
        return found[marker_id]

    def pose(self, image: np.ndarray, marker_id: int) -> tuple[np.ndarray, float]:
        """The marker's position (x, y, z) and heading (rad) in the table frame."""
        seen = detect_markers(image)
        if marker_id not in seen or marker_id not in self.heights:
            raise FiducialError(f"marker {marker_id} is not in view")
        height = self.heights[marker_id]
        return marker_position(self.frame, seen[marker_id], height), marker_yaw(self.frame, seen[marker_id], height)
