"""Square, padded crops around boxes, the same at training and at inference (thesis 3.4).

The crop is centred on the box, its side is ``padding`` times the longer box side (at least
``min_size`` pixels, so small targets keep some context), and it is resampled to ``size`` x ``size``.
Regions outside the image are filled by replicating the border, so a target at the edge is still
centred.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np


def crop_window(box: Sequence[float], padding: float, min_size: float) -> tuple[float, float, float]:
    """Centre ``(cx, cy)`` and side of the square window for ``box`` (xyxy pixels)."""
    x1, y1, x2, y2 = (float(v) for v in box[:4])
    side = max(x2 - x1, y2 - y1, 1.0) * padding
    return (x1 + x2) / 2.0, (y1 + y2) / 2.0, max(side, min_size)


def square_crop(
    image: np.ndarray, box: Sequence[float], size: int, padding: float = 1.5, min_size: float = 32.0
) -> np.ndarray:
    """One ``size`` x ``size`` crop (same channels as ``image``) around ``box``.

    Args:
        image: H x W (x C) uint8 frame.
        box: (x1, y1, x2, y2) in pixels of ``image``.
        size: output side in pixels.
        padding: window side / longer box side.
        min_size: smallest window side in frame pixels.
    """
    cx, cy, side = crop_window(box, padding, min_size)
    scale = size / side
    # Affine map from frame to crop: pixel centres of the window land on the crop's pixel centres.
    m = np.array(
        [[scale, 0.0, size / 2.0 - cx * scale], [0.0, scale, size / 2.0 - cy * scale]], dtype=np.float64
    )
    interp = cv2.INTER_AREA if scale < 1.0 else cv2.INTER_LINEAR
    return cv2.warpAffine(image, m, (size, size), flags=interp, borderMode=cv2.BORDER_REPLICATE)


def crops_for_boxes(
    image: np.ndarray,
    boxes: Sequence[Sequence[float]],
    size: int,
    padding: float = 1.5,
    min_size: float = 32.0,
) -> list[np.ndarray]:
    """Crops for several boxes of one frame (see :func:`square_crop`)."""
    return [square_crop(image, b, size, padding, min_size) for b in boxes]


def pseudo_ir(image_bgr: np.ndarray, blur_sigma: float = 1.0) -> np.ndarray:
    """Pseudo-IR from a colour image as in the thesis: grey, Gaussian blur, normalise, equalise, invert.

    Returns a grey image replicated to 3 channels (the layout IR frames have in the pipeline).
    """
    grey = cv2.cvtColor(image_bgr, cv2.COLOR_BGR2GRAY) if image_bgr.ndim == 3 else image_bgr
    grey = cv2.GaussianBlur(grey, (0, 0), blur_sigma)
    grey = cv2.normalize(grey, None, 0, 255, cv2.NORM_MINMAX)
    grey = cv2.equalizeHist(grey)
    grey = cv2.bitwise_not(grey)
    return cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)
