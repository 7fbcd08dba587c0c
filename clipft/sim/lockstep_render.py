"""One GL context draws the K scenes of a lockstep batch side by side, read back once a step.

Each ``mujoco.Renderer`` has its own GL context and framebuffer, so K scenes cost K context
switches and K read-backs a control step, and every read-back waits for llvmpipe to rasterise
that one frame. Here the K scenes of one task (their ``updated_scene``, each culled and narrowed
as its own renderer would) are drawn into K viewports of one framebuffer, a row of K images, and
read back together: one context, one wait. MuJoCo's drawing is the same; llvmpipe rounds a few
edge pixels by one level differently away from the framebuffer's origin.
"""

from __future__ import annotations

import numpy as np

from clipft.sim.metaworld_scene import load_simulator, render_backend_error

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
        for row in rows:
            self.draw(row, self.scenes[row].updated_scene())
        self.read_back()
        return self.copy_out(rows, out)

    def draw(self, row: int, scene) -> None:
        """Draw one updated ``mjvScene`` into the viewport of ``row`` (the context made current)."""
        self._mujoco.mjr_render(self._rects[row], scene, self._context)

    def read_back(self) -> None:
        """Read the whole framebuffer (waits for llvmpipe to rasterise every viewport drawn)."""
        self._mujoco.mjr_readPixels(self._buffer, None, self._whole, self._context)

    def copy_out(self, rows, out: np.ndarray) -> np.ndarray:
        """Write the read-back images of ``rows`` into ``out[row]``, upright as each scene's ``render``."""
        size = self.size
        for row in rows:
            top, left = (row // self.per_row) * size, (row % self.per_row) * size
            tile = self._buffer[top : top + size, left : left + size]  # GL's rows: bottom first
            # mujoco.Renderer flips the rows; a flipped (corner) camera turns the image 180 degrees
            out[row] = tile[:, ::-1] if self.scenes[row].flipped else tile[::-1]
        return out

    def make_current(self) -> None:
        """Make this renderer's GL context the current one (before ``draw``)."""
        self._gl.make_current()

    def close(self) -> None:
        if self._context is not None:
            self._gl.make_current()
            self._context.free()
            self._context = None
            self._gl.free()
