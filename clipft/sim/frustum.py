"""A fixed camera's view of a crop: its frustum, and the geoms wholly outside it.

The fast path renders only a model's view of the camera image (``ImageView``): ``narrow_frustum``
narrows MuJoCo's camera to the crop and ``FrustumCull`` leaves out each frame the geoms that lie
wholly outside it, which changes no pixel (tested).
"""

from __future__ import annotations

import numpy as np


def narrow_frustum(scene, box: tuple[float, float, float, float]) -> None:
    """Narrow the frustum of an updated ``mjvScene`` (a square camera image) to ``box``
    (left, top, right, bottom fractions of the image): the viewport then shows only that region."""
    for camera in scene.camera:
        half_width = (camera.frustum_top - camera.frustum_bottom) / 2  # square image: width = height
        left = camera.frustum_center - half_width
        top, height = camera.frustum_top, camera.frustum_top - camera.frustum_bottom
        new_left, new_right = left + 2 * half_width * box[0], left + 2 * half_width * box[2]
        camera.frustum_center = (new_left + new_right) / 2
        camera.frustum_width = (new_right - new_left) / 2
        camera.frustum_top, camera.frustum_bottom = top - height * box[1], top - height * box[3]


HIDDEN_GEOM_GROUP = 5
"""A geom group MuJoCo's default ``mjvOption`` does not draw: geoms outside a view are moved into it."""


class FrustumCull:
    """Leaves out of a fixed camera's view the geoms that lie wholly outside its frustum.

    MuJoCo sends every geom to the GL, and llvmpipe transforms every vertex of it; a model's view
    of a crop leaves most of the Sawyer's base and shoulder (about half the faces) outside. A geom
    whose bounding box (``geom_aabb``) has all 8 corners beyond one frustum plane cannot touch a
    pixel (no shadows or reflections are drawn), so the image is the same without it. Planes and
    infinite or height-field geoms are always drawn.
    """

    _CULLABLE = (2, 3, 4, 5, 6, 7)  # sphere, capsule, ellipsoid, cylinder, box, mesh

    def __init__(self, render_model, scene) -> None:
        """``render_model``: the renderer's own model (its ``geom_group`` is rewritten each frame);
        ``scene``: its ``mjvScene`` after ``mjv_updateScene`` (and ``narrow_frustum``). Its two GL
        cameras are the eyes of a stereo pair, the camera's ``ipd`` apart; a mono image is drawn
        from their average (as ``mjr_render`` does), so the frustum is that camera's."""
        import mujoco

        camera = mujoco.mjv_averageCamera(scene.camera[0], scene.camera[1])
        self.group = render_model.geom_group  # a view of the model's array: writes go to MuJoCo
        self.groups = self.group.copy()
        self.candidates = np.flatnonzero(
            np.isin(render_model.geom_type, self._CULLABLE) & (self.groups < HIDDEN_GEOM_GROUP)
        )
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=np.float64).T
        aabb = render_model.geom_aabb[self.candidates]
        self.corners = aabb[:, :3, None] + signs[None] * aabb[:, 3:, None]  # (G, 3, 8), geom frame
        forward, up = np.array(camera.forward, dtype=np.float64), np.array(camera.up, dtype=np.float64)
        right, near = np.cross(forward, up), float(camera.frustum_near)
        half = (camera.frustum_top - camera.frustum_bottom) / 2  # square viewport: half width = half height
        left, right_edge = camera.frustum_center - half, camera.frustum_center + half
        self.origin = np.array(camera.pos, dtype=np.float64)[None, :, None]
        # outward normals of the left, right, bottom, top and near planes, and their offsets
        self.normals = np.stack(
            [
                -right + (left / near) * forward,
                right - (right_edge / near) * forward,
                -up + (camera.frustum_bottom / near) * forward,
                up - (camera.frustum_top / near) * forward,
                -forward,
            ]
        )[None]
        self.offsets = np.array([0.0, 0.0, 0.0, 0.0, near])[None, :, None]

    def outside(self, data) -> np.ndarray:
        """Ids of the candidate geoms wholly outside the frustum in ``data``'s state."""
        rotations = data.geom_xmat[self.candidates].reshape(-1, 3, 3)
        world = data.geom_xpos[self.candidates, :, None] + rotations @ self.corners  # (G, 3, 8)
        beyond = self.normals @ (world - self.origin) + self.offsets > 0  # (G, planes, 8)
        return self.candidates[beyond.all(axis=2).any(axis=1)]

    def apply(self, data) -> int:
        """Hide the geoms outside the frustum for the next ``mjv_updateScene``; how many were hidden."""
        hidden = self.outside(data)
        self.group[:] = self.groups
        self.group[hidden] = HIDDEN_GEOM_GROUP
        return len(hidden)

    def restore(self) -> None:
        """Give the model back the geom groups it had (before a cull of another frustum is set up)."""
        self.group[:] = self.groups


def is_fixed_camera(model, camera: str) -> bool:
    """Whether the named camera is fixed in the world (its frustum is the same every frame)."""
    import mujoco

    index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    return index >= 0 and model.cam_bodyid[index] == 0 and model.cam_mode[index] == mujoco.mjtCamLight.mjCAMLIGHT_FIXED
