"""Which points of a clipft scene a fixed camera's image shows: a pinhole projection through MuJoCo's camera.

Training uses it to find the frames whose object has left the view (``data.out_of_view_label``).
"""

from __future__ import annotations

import math

import numpy as np

from clipft.tasks import TaskSpec

_POSES: dict[tuple[str, str, int], tuple[np.ndarray, np.ndarray, float]] = {}


def camera_pose(task: TaskSpec, camera: str, image_size: int) -> tuple[np.ndarray, np.ndarray, float]:
    """A rearrangement scene's fixed camera: its position, its axes (columns: x, y, z in the world) and
    tan(fovy / 2), from the scene's model (built once per task, camera and size)."""
    import mujoco

    from clipft.sim.scenes import make_scene

    key = (task.name, camera, image_size)
    if key not in _POSES:
        if task.simulator != "rearrange":
            raise ValueError(
                f"task {task.name!r}: the view check is for clipft's rearrangement twins, not {task.simulator}"
            )
        scene = make_scene(task, camera=camera, image_size=image_size)
        try:
            mujoco.mj_forward(scene.model, scene.data)
            view = scene.data.cam(camera)
            half = math.tan(math.radians(float(scene.model.cam(camera).fovy[0])) / 2)
            _POSES[key] = (view.xpos.copy(), view.xmat.reshape(3, 3).copy(), half)
        finally:
            scene.close()
    return _POSES[key]


def points_in_view(
    task: TaskSpec, camera: str, image_size: int, points: np.ndarray, crop: list[int] | None = None
) -> np.ndarray:
    """(N,) bool: whether each world point (N, 3) projects inside the square ``image_size`` image of the
    scene's fixed ``camera`` (inside ``crop``, [left, top, right, bottom] pixels of it, where given) and lies
    in front of it. Only clipft's rearrangement scenes: MetaWorld's objects do not leave its views."""
    position, axes, half = camera_pose(task, camera, image_size)
    local = (np.asarray(points, dtype=np.float64).reshape(-1, 3) - position) @ axes
    depth = -local[:, 2]  # the camera looks along its -z
    with np.errstate(divide="ignore", invalid="ignore"):
        column = (local[:, 0] / (depth * half) + 1) / 2 * image_size
        row = (1 - local[:, 1] / (depth * half)) / 2 * image_size
    left, top, right, bottom = crop or (0, 0, image_size, image_size)
    return (depth > 0) & (column >= left) & (column < right) & (row >= top) & (row < bottom)
