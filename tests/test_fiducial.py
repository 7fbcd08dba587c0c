"""Object positions from ArUco markers on rendered images of the box scene (known ground truth)."""

import numpy as np
import pytest

from clipft.robots import fiducial
from clipft.sim.metaworld_scene import Variation
from clipft.tasks import REARRANGE_TASKS

pytestmark = pytest.mark.metaworld  # renders with MuJoCo


@pytest.fixture(scope="module")
def marked_scene():
    from clipft.sim.rearrange import RearrangeScene

    scene = RearrangeScene(REARRANGE_TASKS["box-rearrangement"], image_size=640, markers=True)
    yield scene
    scene.close()


def scene_references():
    from clipft.sim.rearrange import MARKER_BLACK, MARKER_TILE, REFERENCE_MARKERS

    return [fiducial.ReferenceMarker(i, x, y, MARKER_TILE * MARKER_BLACK) for i, (x, y) in REFERENCE_MARKERS.items()]


def test_centre_pixel_is_where_the_diagonals_cross():
    corners = np.array([[0.0, 0.0], [4.0, 0.0], [3.0, 2.0], [1.0, 2.0]])  # a trapezoid
    centre = fiducial.marker_centre_pixel(corners)
    np.testing.assert_allclose(centre, [2.0, 4.0 / 3.0])


def test_calibration_and_positions_within_5_mm_where_a_homography_errs_by_centimetres(marked_scene, tmp_path):
    from clipft.sim.rearrange import BOX_HALF, RED_MARKER, YELLOW_MARKER

    scene = marked_scene
    intrinsics = fiducial.CameraIntrinsics.from_fovy(float(scene.model.cam("corner4").fovy[0]), 640, 640)
    scene.reset(Variation(0, 0))
    frame = fiducial.calibrate(scene.render(), intrinsics, scene_references())
    assert frame.reprojection_error_px < 1.0
    np.testing.assert_allclose(frame.camera_centre(), scene.model.cam("corner4").pos, atol=0.01)
    frame = fiducial.TableFrame.load(frame.save(tmp_path / "table.json"))  # what clipft calibrate writes
    source = fiducial.MarkerPositionSource(frame, {RED_MARKER: 2 * BOX_HALF, YELLOW_MARKER: 2 * BOX_HALF})
    errors, homography_errors = [], []
    for index in range(8):
        observation = scene.reset(Variation(0, index))
        image = scene.render()
        found = source.positions(image)
        truths = {RED_MARKER: observation.object_position, YELLOW_MARKER: scene.obstacle}
        for marker_id, position in found.items():
            errors.append(np.linalg.norm((position - truths[marker_id])[:2]))
            corners = fiducial.detect_markers(image)[marker_id]
            homography = fiducial.homography_position(frame, image, corners)
            homography_errors.append(np.linalg.norm((homography - truths[marker_id])[:2]))
    assert len(errors) >= 12  # nearly every marker found
    assert max(errors) <= 0.005
    assert np.mean(homography_errors) > 0.02  # ignoring the box's 5 cm height misplaces it


def test_a_markers_heading_follows_the_object_it_is_on(marked_scene):
    """A base's heading from the marker on its object (``clipft run --marker-heading``): rotate the red
    box (and its marker) about z and read the marker's top-edge direction back."""
    from clipft.sim.rearrange import BOX_HALF, RED_MARKER

    scene = marked_scene
    intrinsics = fiducial.CameraIntrinsics.from_fovy(float(scene.model.cam("corner4").fovy[0]), 640, 640)
    scene.reset(Variation(0, 3))
    frame = fiducial.calibrate(scene.render(), intrinsics, scene_references())
    source = fiducial.MarkerPositionSource(frame, {RED_MARKER: 2 * BOX_HALF})
    _, unrotated = source.pose(scene.render(), RED_MARKER)
    for yaw in (0.4, -0.7, 1.1):
        scene._state.heading = yaw
        scene._sync()
        position, heading = source.pose(scene.render(), RED_MARKER)
        assert np.angle(np.exp(1j * (heading - unrotated - yaw))) == pytest.approx(0.0, abs=np.radians(1.0))
        assert np.linalg.norm((position - scene._state.position)[:2]) < 0.005
    reference = scene_references()[0]  # a reference marker's edge lies along the table's +x
    corners = fiducial.detect_markers(scene.render())[reference.id]
    assert fiducial.marker_yaw(frame, corners, 0.0) == pytest.approx(0.0, abs=np.radians(1.0))
    with pytest.raises(fiducial.FiducialError, match="marker 7 is not in view"):
        source.pose(scene.render(), 7)


def test_missing_markers_and_calibration_files_are_clear_errors(tmp_path):
    blank = np.full((120, 160, 3), 255, dtype=np.uint8)
    with pytest.raises(fiducial.FiducialError, match="at least 2 of the reference markers"):
        fiducial.calibrate(blank, fiducial.CameraIntrinsics.from_fovy(45, 160, 120), scene_references())
    with pytest.raises(fiducial.FiducialError, match="run `clipft calibrate` first"):
        fiducial.TableFrame.load(tmp_path / "missing.json")
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(fiducial.FiducialError, match="not a clipft table calibration"):
        fiducial.TableFrame.load(tmp_path / "bad.json")
