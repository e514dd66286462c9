"""Synthetic textured frames warped by a known homography (for tests and the timing script)."""

from __future__ import annotations

import cv2
import numpy as np

# Project pixels have their origin at a pixel's corner; OpenCV indexes pixel centres.
_C = np.array([[1.0, 0.0, -0.5], [0.0, 1.0, -0.5], [0.0, 0.0, 1.0]])


def textured_background(rng: np.random.Generator, width: int, height: int, blur: float = 2.0) -> np.ndarray:
    """Grey uint8 image with multi-scale texture (ground-like clutter)."""
    img = np.zeros((height, width), np.float32)
    for scale, amp in ((1, 0.4), (4, 0.35), (16, 0.25)):
        small = rng.random((max(2, height // scale), max(2, width // scale))).astype(np.float32)
        img += amp * cv2.resize(small, (width, height), interpolation=cv2.INTER_CUBIC)
    img = cv2.GaussianBlur(img, (0, 0), blur)
    img = (img - img.min()) / max(1e-6, float(img.max() - img.min()))
    return (img * 255).astype(np.uint8)


def view(canvas: np.ndarray, H_canvas_to_view: np.ndarray, width: int, height: int) -> np.ndarray:  # noqa: N803
    """Render ``canvas`` as seen through a homography from canvas to view (project coordinates)."""
    M = _C @ H_canvas_to_view @ np.linalg.inv(_C)  # noqa: N806
    return cv2.warpPerspective(
        canvas, M, (width, height), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT
    )


def translation(dx: float, dy: float) -> np.ndarray:
    """3x3 translation homography."""
    return np.array([[1.0, 0.0, dx], [0.0, 1.0, dy], [0.0, 0.0, 1.0]])
