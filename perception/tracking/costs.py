"""Association costs between predicted track boxes and detections (all vectorised)."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, M) IoU between xyxy boxes ``a`` (N, 4) and ``b`` (M, 4)."""
    if len(a) == 0 or len(b) == 0:
        return np.zeros((len(a), len(b)))
    ix1 = np.maximum(a[:, None, 0], b[None, :, 0])
    iy1 = np.maximum(a[:, None, 1], b[None, :, 1])
    ix2 = np.minimum(a[:, None, 2], b[None, :, 2])
    iy2 = np.minimum(a[:, None, 3], b[None, :, 3])
    inter = np.clip(ix2 - ix1, 0, None) * np.clip(iy2 - iy1, 0, None)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    union = area_a[:, None] + area_b[None, :] - inter
    return inter / np.maximum(union, 1e-9)


def normalised_centre_distance(a: np.ndarray, b: np.ndarray, min_px: float) -> np.ndarray:
    """(N, M) centre distance divided by max(mean box diagonal of the pair, ``min_px``)."""
    if len(a) == 0 or len(b) == 0:
        return np.zeros((len(a), len(b)))
    ca = (a[:, :2] + a[:, 2:]) / 2
    cb = (b[:, :2] + b[:, 2:]) / 2
    d = np.linalg.norm(ca[:, None, :] - cb[None, :, :], axis=2)
    da = np.hypot(a[:, 2] - a[:, 0], a[:, 3] - a[:, 1])
    db = np.hypot(b[:, 2] - b[:, 0], b[:, 3] - b[:, 1])
    norm = np.maximum((da[:, None] + db[None, :]) / 2, min_px)
    return d / norm


def association_cost(a: np.ndarray, b: np.ndarray, kind: str, min_px: float) -> np.ndarray:
    """Cost in [0, 1]: ``1 - IoU`` or its average with the saturated normalised centre distance."""
    c = 1.0 - iou_matrix(a, b)
    if kind == "iou+distance":
        c = 0.5 * c + 0.5 * np.minimum(normalised_centre_distance(a, b, min_px), 1.0)
    return c


def linear_assignment(cost: np.ndarray, thresh: float) -> tuple[list[tuple[int, int]], list[int], list[int]]:
    """Minimum-cost matching keeping pairs with cost <= ``thresh``.

    Returns (matches, unmatched rows, unmatched cols).
    """
    n, m = cost.shape
    if n == 0 or m == 0:
        return [], list(range(n)), list(range(m))
    # Costs above the threshold are made prohibitive so they never displace a valid pair.
    c = np.where(cost <= thresh, cost, thresh + 1e3)
    rows, cols = linear_sum_assignment(c)
    matches = [(int(r), int(k)) for r, k in zip(rows, cols, strict=True) if cost[r, k] <= thresh]
    mr = {r for r, _ in matches}
    mc = {k for _, k in matches}
    return matches, [r for r in range(n) if r not in mr], [k for k in range(m) if k not in mc]
