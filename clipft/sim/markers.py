"""ArUco marker images: what the simulated box scene prints on its tiles and boxes.

The fiducial position source (``clipft.robots.fiducial``) detects markers of the same
dictionary; the drawing lives here, below both, so the scenes need nothing from ``robots``.
"""

from __future__ import annotations

import numpy as np

from clipft.errors import FiducialError

DICTIONARY = "DICT_4X4_50"
"""The ArUco dictionary clipft prints and detects (small markers, robust at low resolution)."""


def opencv():
    """The cv2 module, or a FiducialError saying how to install it."""
    try:
        import cv2
    except ImportError as error:  # pragma: no cover - installed by make install
        raise FiducialError("fiducial positions need OpenCV: pip install opencv-python-headless") from error
    return cv2


def marker_png(marker_id: int, pixels: int = 120, border: int = 20) -> bytes:
    """A printable marker image (PNG bytes) with a white quiet zone of ``border`` pixels."""
    import io

    from PIL import Image

    cv2 = opencv()
    marker = cv2.aruco.generateImageMarker(
        cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, DICTIONARY)), marker_id, pixels
    )
    marker = np.pad(marker, border, constant_values=255)
    stream = io.BytesIO()
    Image.fromarray(marker).convert("RGB").save(stream, format="PNG")
    return stream.getvalue()
