"""Association costs between predicted track boxes and detections (all vectorised)."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

# Scalars as 0-d arrays: numpy's per-call cost is lower than with a Python float.
_ZERO, _HALF, _ONE, _TINY = np.array(0.0), np.array(0.5), np.array(1.0), np.array(1e-9)


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, M) IoU between xyxy boxes ``a`` (N, 4) and ``b`` (M, 4)."""
    if len(a) == 0 or len(b) == 0:
        return np.zeros((len(a), len(b)))
    # Per-coordinate (N, M) arrays: numpy is slow on broadcasts whose last axis has length 2.
    iw = np.minimum(a[:, 2, None], b[None, :, 2]) - np.maximum(a[:, 0, None], b[None, :, 0])
    ih = np.minimum(a[:, 3, None], b[None, :, 3]) - np.maximum(a[:, 1, None], b[None, :, 1])
    inter = np.maximum(iw, 0.0) * np.maximum(ih, 0.0)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    union = area_a[:, None] + area_b[None, :] - inter
    return inter / np.maximum(union, 1e-9)


def normalised_centre_distance(a: np.ndarray, b: np.ndarray, min_px: float | np.ndarray) -> np.ndarray:
    """(N, M) centre distance divided by max(mean box diagonal of the pair, ``min_px``).

    ``min_px`` may be a per-row (N,) array, e.g. grown with each track's position uncertainty.
    """
    if len(a) == 0 or len(b) == 0:
        return np.zeros((len(a), len(b)))
    dx = (a[:, 0, None] + a[:, 2, None]) - (b[None, :, 0] + b[None, :, 2])
    dy = (a[:, 1, None] + a[:, 3, None]) - (b[None, :, 1] + b[None, :, 3])
    da = np.hypot(a[:, 2] - a[:, 0], a[:, 3] - a[:, 1])
    db = np.hypot(b[:, 2] - b[:, 0], b[:, 3] - b[:, 1])
    floor = 2.0 * (np.asarray(min_px, dtype=float)[:, None] if np.ndim(min_px) else float(min_px))
    norm = np.maximum(da[:, None] + db[None, :], floor)
    # Both the centre difference and the diagonal sum are doubled, so the ratio is unchanged.
    return np.hypot(dx, dy) / norm


def association_cost(a: np.ndarray, b: np.ndarray, kind: str, min_px: float | np.ndarray) -> np.ndarray:
    """Cost in [0, 1]: ``1 - IoU`` or its average with the saturated normalised centre distance."""
    if kind == "iou+distance":
        return iou_distance_cost(a, b, min_px)
    return 1.0 - iou_matrix(a, b)


def iou_distance_cost(a: np.ndarray, b: np.ndarray, min_px: float | np.ndarray) -> np.ndarray:
    """``association_cost(a, b, "iou+distance", min_px)`` in one pass: the same arithmetic as
    :func:`iou_matrix` and :func:`normalised_centre_distance`, in the same order (so the same
    values), with x and y as the leading axis of (2, N, M) arrays to halve the number of calls."""
    if len(a) == 0 or len(b) == 0:
        return np.ones((len(a), len(b)))
    # Coordinates as contiguous rows: broadcasts over strided column views cost ~3x more. In-place
    # steps (out=) where a temporary is not needed again: the same operations, fewer allocations.
    at, bt = np.ascontiguousarray(a.T), np.ascontiguousarray(b.T)  # (4, N), (4, M)
    lo, hi = at[:2, :, None], at[2:, :, None]
    blo, bhi = bt[:2, None, :], bt[2:, None, :]
    iwh = np.minimum(hi, bhi)  # (2, N, M)
    iwh -= np.maximum(lo, blo)
    np.maximum(iwh, _ZERO, out=iwh)
    inter = iwh[0] * iwh[1]
    wa, wb = at[2:] - at[:2], bt[2:] - bt[:2]  # (2, N), (2, M)
    union = (wa[0] * wa[1])[:, None] + (wb[0] * wb[1])[None, :]
    union -= inter
    np.maximum(union, _TINY, out=union)
    np.divide(inter, union, out=union)
    cost = np.subtract(_ONE, union, out=union)  # 1 - IoU
    d = (at[:2] + at[2:])[:, :, None] - (bt[:2] + bt[2:])[:, None, :]  # doubled centre offsets
    floor = 2.0 * (np.asarray(min_px, dtype=float)[:, None] if np.ndim(min_px) else float(min_px))
    norm = np.hypot(wa[0], wa[1])[:, None] + np.hypot(wb[0], wb[1])[None, :]
    np.maximum(norm, floor, out=norm)
    dist = np.hypot(d[0], d[1])
    dist /= norm
    np.minimum(dist, _ONE, out=dist)
    # 0.5 * cost + 0.5 * dist, to the bit: halving is exact, so it commutes with the sum's rounding.
    dist += cost
    dist *= _HALF
    return dist


def linear_assignment(
    cost: np.ndarray, thresh: float, most_matches: bool = False
) -> tuple[list[tuple[int, int]], list[int], list[int]]:
    """Minimum-cost matching keeping pairs with cost <= ``thresh``.

    ``most_matches=True`` takes the largest number of pairs under the threshold and the lowest cost
    among those. Otherwise a pair is worth ``thresh - cost``: leaving a track and a detection
    unmatched costs ``thresh`` in all, as in ByteTrack's ``lap.lapjv(extend_cost=True,
    cost_limit=thresh)``, so two mediocre pairs never displace one good pair.

    Returns (matches, unmatched rows, unmatched cols).
    """
    n, m = cost.shape
    if n == 0 or m == 0:
        return [], list(range(n)), list(range(m))
    valid = cost <= thresh
    if not np.count_nonzero(valid):  # nothing to match (the solver's pairs would all be dropped below)
        return [], list(range(n)), list(range(m))
    if n == 1 and m == 1:
        return [(0, 0)], [], []
    # Pairs over the threshold get a cost no valid pair can lose to: with most_matches any valid pair
    # beats them, otherwise they are worth exactly as much as leaving both ends unmatched.
    c = np.where(valid, cost, thresh + 1e3) if most_matches else np.where(valid, cost - thresh, 0.0)
    rows, cols = linear_sum_assignment(c)
    ok = valid[rows, cols]
    if np.count_nonzero(ok) < len(ok):  # else every solver pair is a match: no masks
        rows, cols = rows[ok], cols[ok]
    rows, cols = rows.tolist(), cols.tolist()
    # Python sets beat numpy masks at these sizes (tens of rows).
    taken_r, taken_c = set(rows), set(cols)
    return (
        list(zip(rows, cols, strict=True)),
        [r for r in range(n) if r not in taken_r],
        [c for c in range(m) if c not in taken_c],
    )
