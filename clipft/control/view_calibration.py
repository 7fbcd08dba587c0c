"""Calibration of each trial's view to the view a model was trained on (``ScorerConfig.view_reference``).

A camera bumped by a centimetre, or a scene under another light, shows the same motion shifted, turned,
brighter or tinted, and a small model reads the signal wrong. At a trial's first image the calibration
finds the rotation and translation that align it to the reference (OpenCV's ECC, Euclidean, on grey
images), the per-channel gain and offset that give it the training frames' mean and spread, and a
smooth gain field that evens out what a light from another side brightens or darkens (the ratio of the
reference's and the image's low-passed background, where the image shows the background); every later
image of the trial gets the same correction, so the change between two frames is still the motion. It
acts on the model's input (after its crop and resize), so whole images and rendered views are treated
alike. The reference is the median of the training frames (their still background) and their
statistics (``ViewReference.of_frames``; ``clipft.scorers`` reads the frames from the datasets)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

REFERENCE_FRAMES = 512
"""At most this many training frames (evenly spread) make the median image and the statistics."""
FIELD_SIGMA = 1 / 8
"""The gain field's Gaussian low-pass, as a fraction of the image side: the scale of a light's shading."""
FIELD_BACKGROUND = 40.0
"""Pixels within this mean absolute difference (grey levels) of the reference count as its background."""
FIELD_RANGE = (0.5, 2.0)
"""The gain field's bounds."""


@dataclass(frozen=True)
class ViewReference:
    """The training view of one task at a model's input: its still background and its colours."""

    image: np.ndarray
    """(S, S) float32 grey median of the training frames, smoothed as ``grey`` smooths."""
    colour: np.ndarray
    """(3, S, S) float64 median of the training frames (their still background)."""
    mean: np.ndarray
    """(3,) per-channel mean of the training frames' pixels (0-255)."""
    std: np.ndarray
    """(3,) per-channel standard deviation of those pixels."""

    @staticmethod
    def of_frames(pixels: torch.Tensor, smooth: float = 0.0) -> ViewReference:
        """The reference of (N, 3, S, S) uint8 training frames, those it keeps smoothed as a column's images
        are (``smooth_pixels``)."""
        from clipft.preprocess import smooth_pixels

        step = max(1, len(pixels) // REFERENCE_FRAMES)
        frames = smooth_pixels(pixels[::step], smooth).numpy()
        median = np.median(frames, axis=0).astype(np.uint8)  # (3, S, S)
        values = frames.transpose(1, 0, 2, 3).reshape(3, -1).astype(np.float64)
        return ViewReference(grey(median), median.astype(np.float64), values.mean(axis=1), values.std(axis=1))


def grey(pixels: np.ndarray) -> np.ndarray:
    """(S, S) float32 grey image, smoothed, of a (3, S, S) uint8 image: what ECC aligns."""
    import cv2

    image = np.ascontiguousarray(pixels.transpose(1, 2, 0))
    return cv2.GaussianBlur(cv2.cvtColor(image, cv2.COLOR_RGB2GRAY).astype(np.float32) / 255.0, (5, 5), 0)


class ViewCalibration:
    """The corrections of K trials, found at their first images (``start``) and applied to every image."""

    def __init__(self, reference: ViewReference):
        self.reference = reference
        self.warps: list[np.ndarray] = []
        self.gain = self.offset = self.field = None

    def start(self, pixels: torch.Tensor) -> torch.Tensor:
        """Find each trial's correction from its first (K, 3, S, S) uint8 image; returns them corrected."""
        import cv2

        criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 200, 1e-6)
        self.warps = []
        for image in pixels.numpy():
            warp = np.eye(2, 3, dtype=np.float32)
            try:
                _, warp = cv2.findTransformECC(
                    self.reference.image, grey(image), warp, cv2.MOTION_EUCLIDEAN, criteria, None, 5
                )
            except cv2.error:  # no convergence (e.g. a blank image): leave the view as it is
                warp = np.eye(2, 3, dtype=np.float32)
            self.warps.append(warp)
        aligned = self._align(pixels.numpy(), self.warps).astype(np.float64)
        mean = aligned.mean(axis=(2, 3))
        std = np.maximum(aligned.std(axis=(2, 3)), 1.0)
        self.gain = self.reference.std / std  # (K, 3)
        self.offset = self.reference.mean - mean * self.gain
        matched = aligned * self.gain[:, :, None, None] + self.offset[:, :, None, None]
        self.field = self._field(matched)
        return _pixels(matched * self.field)

    def apply(self, pixels: torch.Tensor, rows: np.ndarray | None = None) -> torch.Tensor:
        """(K', 3, S, S) uint8 images of the trials ``rows`` (all when None), corrected as their first."""
        index = np.arange(len(self.warps)) if rows is None else np.asarray(rows)
        if index.dtype == bool:
            index = np.flatnonzero(index)
        aligned = self._align(pixels.numpy(), [self.warps[row] for row in index]).astype(np.float64)
        return self._colour(aligned, index)

    def _field(self, matched: np.ndarray) -> np.ndarray:
        """(K, 3, S, S) gain fields of K colour-matched first images: the reference's low-passed background
        over theirs, counting only the pixels that show the background (normalised convolution)."""
        reference = self.reference.colour[None]
        background = np.abs(matched - reference).mean(axis=1, keepdims=True) < FIELD_BACKGROUND
        weight = np.broadcast_to(background + 1e-3, matched.shape)
        sigma = FIELD_SIGMA * matched.shape[-1]
        field = (_low_pass(weight * reference, sigma) + 1.0) / (_low_pass(weight * matched, sigma) + 1.0)
        return np.clip(field, *FIELD_RANGE)

    @staticmethod
    def _align(images: np.ndarray, warps: list[np.ndarray]) -> np.ndarray:
        import cv2

        side = images.shape[-1]
        flags = cv2.INTER_LINEAR + cv2.WARP_INVERSE_MAP
        return np.stack(
            [
                cv2.warpAffine(
                    np.ascontiguousarray(image.transpose(1, 2, 0)),
                    warp,
                    (side, side),
                    flags=flags,
                    borderMode=cv2.BORDER_REPLICATE,
                ).transpose(2, 0, 1)
                for image, warp in zip(images, warps, strict=True)
            ]
        )

    def _colour(self, images: np.ndarray, index: np.ndarray) -> torch.Tensor:
        """The aligned images of the trials ``index`` with their gain, offset and field."""
        gain, offset = self.gain[index][:, :, None, None], self.offset[index][:, :, None, None]
        return _pixels((images * gain + offset) * self.field[index])


def _pixels(images: np.ndarray) -> torch.Tensor:
    """(K, 3, S, S) uint8 of float images: rounded and clipped to 0-255."""
    return torch.from_numpy(np.clip(np.rint(images), 0, 255).astype(np.uint8))


def _low_pass(images: np.ndarray, sigma: float) -> np.ndarray:
    """Each channel of (K, 3, S, S) float images blurred by a Gaussian of ``sigma`` pixels."""
    import cv2

    return np.stack(
        [
            [cv2.GaussianBlur(plane, (0, 0), sigmaX=sigma, borderType=cv2.BORDER_REFLECT) for plane in image]
            for image in np.ascontiguousarray(images, dtype=np.float64)
        ]
    )
