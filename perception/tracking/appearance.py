"""A detection's appearance against its surroundings, for telling apart targets that position cannot.

Tiny targets (a few pixels) carry no texture a learned embedding could use, but a white drone and a
dark one differ in how they stand out from the sky round them. The signature is the mean colour inside
the box less the mean of a ring round it, in [0, 1] units per channel: robust to the sky's own
brightness, which changes as the camera turns.
"""

from __future__ import annotations

import numpy as np


def box_contrast(image: np.ndarray, box: np.ndarray, ring: float = 0.5) -> np.ndarray | None:
    """Mean colour inside ``box`` less the mean of a ring ``ring`` box-sizes wide round it, per channel.

    Args:
        image: (H, W) or (H, W, C) uint8 frame.
        box: xyxy pixel box.
        ring: ring width as a fraction of the box's larger side (at least 2 px).

    Returns:
        (C,) float vector, or None when the box has no pixel inside the image or no ring round it.
    """
    h, w = image.shape[:2]
    left, top, right, bottom = (float(v) for v in box)
    ix0, iy0 = max(int(np.floor(left)), 0), max(int(np.floor(top)), 0)
    ix_end, iy_end = min(int(np.ceil(right)), w), min(int(np.ceil(bottom)), h)
    if ix_end <= ix0 or iy_end <= iy0:
        return None
    pad = max(2, int(round(ring * max(right - left, bottom - top))))
    ox0, oy0 = max(ix0 - pad, 0), max(iy0 - pad, 0)
    ox1, oy1 = min(ix_end + pad, w), min(iy_end + pad, h)
    n_out, n_in = (oy1 - oy0) * (ox1 - ox0), (iy_end - iy0) * (ix_end - ix0)
    if n_out == n_in:  # the box fills the frame: no ring to measure against
        return None
    img = image if image.ndim == 3 else image[:, :, None]
    outer = img[oy0:oy1, ox0:ox1].astype(np.float32)
    s_in = outer[iy0 - oy0 : iy_end - oy0, ix0 - ox0 : ix_end - ox0].sum(axis=(0, 1))
    s_ring = outer.sum(axis=(0, 1)) - s_in
    return (s_in / n_in - s_ring / (n_out - n_in)) / 255.0
