"""One GL context draws the K scenes of a lockstep batch side by side, read back once a step.

Each ``mujoco.Renderer`` has its own GL context and framebuffer, so K scenes cost K context
switches and K read-backs a control step, and every read-back waits for llvmpipe to rasterise
that one frame. Here the K scenes of one task (their ``updated_scene``, each culled and narrowed
as its own renderer would) are drawn into K viewports of one framebuffer, a row of K images, and
read back together: one context, one wait. MuJoCo's drawing is the same; llvmpipe rounds a few
edge pixels by one level differently away from the framebuffer's origin.

The geoms fixed in the world (the table, the fixtures' cases, the walls: ``world_fixed_geoms``) look
the same in every frame of a fixed camera when no shadows or reflections are drawn and every light
is fixed. So each scene's fixed part is drawn once, its colour and depth kept, and each frame draws
only the moving geoms and takes, pixel by pixel, whichever of the two is nearer: the image of the
whole scene (tested), with about two fifths fewer geoms to draw. The fixed part is drawn again whenever one
of its geoms has moved (a reset places the fixtures) or the scene's perturbation was drawn anew (its
camera, lights, colours and distractors hold still through a trial, and the distractors belong to the
fixed part: still bit for bit the whole perturbed scene, tested). Scenes with a transparent geom, which
blends with what lies behind it, are drawn whole.
"""

from __future__ import annotations

import numpy as np

from clipft.sim.metaworld_scene import fixed_lights, load_simulator, render_backend_error

MAX_WIDTH = 8192
"""Widest framebuffer used (pixels); more scenes than fit are drawn and read back in several rows."""


class LockstepRenderer:
    """Renders the scenes of a lockstep batch (``MetaWorldScene``, one task, one view) into one framebuffer."""

    def __init__(self, scenes: list, size: int):
        """``size``: the square image side every scene renders (its view's size)."""
        mujoco = load_simulator()
        self._mujoco = mujoco
        self.scenes = scenes
        self.size = size
        self.per_row = max(1, min(len(scenes), MAX_WIDTH // size))
        self.rows = -(-len(scenes) // self.per_row)
        width, height = self.per_row * size, self.rows * size
        model = scenes[0].scene_model  # the render model (simplified meshes) that the context uploads
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        try:
            self._gl = mujoco.GLContext(width, height)
            self._gl.make_current()
            self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
        except Exception as error:  # mujoco raises FatalError or RuntimeError depending on the backend
            raise render_backend_error(error) from error
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._context)
        self._buffer = np.empty((height, width, 3), dtype=np.uint8)
        self._depth = np.empty((height, width), dtype=np.float32)
        self._background = np.empty((height, width, 3), dtype=np.uint8)  # each scene's fixed part
        # the pixels as 3-byte items: copied where a mask says in one pass, not per colour channel
        self._pixels = self._buffer.reshape(height, width * 3).view("V3")
        self._background_pixels = self._background.reshape(height, width * 3).view("V3")
        self._background_depth = np.full((height, width), np.inf, dtype=np.float32)  # inf: no fixed part
        self._background_poses: list[np.ndarray | None] = [None] * len(scenes)  # its geoms' poses when drawn
        self._background_appearance: list = [None] * len(scenes)  # the scene's perturbation when drawn
        self._composite: np.ndarray | None = None  # per scene: drawn in parts; decided on the first frame
        self._whole = mujoco.MjrRect(0, 0, width, height)
        self._rects = [
            mujoco.MjrRect((number % self.per_row) * size, (number // self.per_row) * size, size, size)
            for number in range(len(scenes))
        ]

    def render(self, rows, out: np.ndarray) -> np.ndarray:
        """Draw the scenes of ``rows`` (indices) and write their images into ``out[row]`` ((K, S, S, 3)
        uint8), as each scene's ``render`` would; the other rows of ``out`` are left as they are."""
        rows = list(rows)
        if not rows:
            return out
        self.make_current()
        first = self._composite is None  # the first frame: whole scenes, then decide which are drawn in parts
        if first:
            self._composite = np.zeros(len(self.scenes), dtype=bool)
        composite = self._composite[rows].any()
        stale = [row for row in rows if self._composite[row] and self._background_moved(row)]
        if stale:
            self._draw_backgrounds(stale)
        for row in rows:
            drawn = self.scenes[row].updated_scene("moving" if self._composite[row] else "all")
            self.draw(row, drawn)
            if first:
                self._composite[row] = self._can_composite(row, drawn)
        if composite:
            self._mujoco.mjr_readPixels(self._buffer, self._depth, self._whole, self._context)
            behind = self._depth >= self._background_depth  # ties: the fixed part, drawn first
            np.copyto(self._pixels, self._background_pixels, where=behind)
        else:
            self.read_back()
        return self.copy_out(rows, out)

    def _can_composite(self, row: int, drawn) -> bool:
        """Whether scene ``row`` can be drawn as a kept fixed part and its moving geoms: a view of a
        fixed camera, fixed lights, and no transparent geom in ``drawn``, its ``mjvScene`` just drawn
        (``mjr_render`` marks the geoms it blends)."""
        scene = self.scenes[row]
        if not scene.fixed_view or not fixed_lights(scene.scene_model):
            return False
        return not any(drawn.geoms[number].transparent for number in range(drawn.ngeom))

    def _fixed_poses(self, row: int) -> np.ndarray:
        scene = self.scenes[row]
        data, fixed = scene.env.data, scene.fixed_geoms
        return np.concatenate([data.geom_xpos[fixed].ravel(), data.geom_xmat[fixed].ravel()])

    def _background_moved(self, row: int) -> bool:
        """Whether a fixed geom of scene ``row`` has moved, or its perturbation was drawn anew, since its
        fixed part was drawn."""
        kept = self._background_poses[row]
        if self._background_appearance[row] is not getattr(self.scenes[row], "appearance", None):
            return True
        return kept is None or not np.array_equal(kept, self._fixed_poses(row))

    def _draw_backgrounds(self, rows: list[int]) -> None:
        """Draw and keep the fixed part (colour and depth) of the scenes of ``rows``."""
        for row in rows:
            self.draw(row, self.scenes[row].updated_scene("fixed"))
            self._background_poses[row] = self._fixed_poses(row)
            self._background_appearance[row] = getattr(self.scenes[row], "appearance", None)
        self._mujoco.mjr_readPixels(self._buffer, self._depth, self._whole, self._context)
        for row in rows:
            tile = self._tile(row)
            self._background[tile] = self._buffer[tile]
            self._background_depth[tile] = self._depth[tile]

    def draw(self, row: int, scene) -> None:
        """Draw one updated ``mjvScene`` into the viewport of ``row`` (the context made current)."""
        self._mujoco.mjr_render(self._rects[row], scene, self._context)

    def read_back(self) -> None:
        """Read the whole framebuffer (waits for llvmpipe to rasterise every viewport drawn)."""
        self._mujoco.mjr_readPixels(self._buffer, None, self._whole, self._context)

    def copy_out(self, rows, out: np.ndarray) -> np.ndarray:
        """Write the read-back images of ``rows`` into ``out[row]``, upright as each scene's ``render``."""
        for row in rows:
            tile = self._buffer[self._tile(row)]  # GL's rows: bottom first
            # mujoco.Renderer flips the rows; a flipped (corner) camera turns the image 180 degrees
            out[row] = tile[:, ::-1] if self.scenes[row].flipped else tile[::-1]
        return out

    def _tile(self, row: int) -> tuple[slice, slice]:
        """Where the viewport of ``row`` lies in the framebuffer's arrays (rows, columns)."""
        size = self.size
        top, left = (row // self.per_row) * size, (row % self.per_row) * size
        return np.s_[top : top + size, left : left + size]

    def make_current(self) -> None:
        """Make this renderer's GL context the current one (before ``draw``)."""
        self._gl.make_current()

    def close(self) -> None:
        if self._context is not None:
            self._gl.make_current()
            self._context.free()
            self._context = None
            self._gl.free()
