"""Which newborn tracks are lost tracks coming back: the matching behind re-find and re-entry.

A lost track waiting for an heir has cues where it may come back: the camera-fixed point where it
was lost (cx, cy of its :data:`ExitPoint`), where the camera motion has carried that point (its
world-fixed prediction), and where its image motion carries it (a target the camera follows). Each
newborn detection is paired with at most one waiting track by the Hungarian method, over the nearest
cue's distance, within each track's gate, with size and appearance as tie-breakers between
candidates, and no pair where a second candidate is nearly as close.
"""

from __future__ import annotations

import numpy as np

from perception.tracking.costs import linear_assignment
from perception.tracking.state import ExitPoint


def exit_point(box: np.ndarray, image_size: tuple[int, int], border_frac: float) -> ExitPoint | None:
    """(cx, cy, w, h) where a just-lost track left the view, or None when it was lost inside it.

    Args:
        box: the track's predicted xyxy box in the frame where it was lost.
        image_size: (width, height) of the frame.
        border_frac: a box within this fraction of min(width, height) of the border has left the view.
    """
    w, h = image_size
    margin = border_frac * min(w, h)
    left, top, right, bottom = (float(v) for v in box)
    if left > margin and top > margin and right < w - margin and bottom < h - margin:
        return None
    cx, cy = (left + right) / 2, (top + bottom) / 2
    return float(np.clip(cx, 0, w)), float(np.clip(cy, 0, h)), right - left, bottom - top


def _best_gated(values: np.ndarray, in_gate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per detection (column): the row with the smallest value among those in the gates, and that
    value (inf where no row is)."""
    masked = np.where(in_gate, values, np.inf)
    rows = masked.argmin(axis=0)
    return rows, masked[rows, np.arange(values.shape[1])]


def _size_ratio(det_cxcywh: np.ndarray, exits: np.ndarray) -> np.ndarray:
    """(T, D) linear size of each detection over each track's size at exit (sqrt of the area ratio)."""
    det_area = det_cxcywh[:, 2] * det_cxcywh[:, 3]
    exit_area = np.maximum(exits[:, 2] * exits[:, 3], 1e-6)
    return np.sqrt(det_area[None, :] / exit_area[:, None])


def _sizes_fit(ratio: np.ndarray, max_ratio: float, smaller_ratio: float) -> np.ndarray:
    """Where a detection's size over a track's size at exit (sqrt-area ratio) is within the heir
    match's gate: at most ``max_ratio`` larger, at most ``smaller_ratio`` (0: ``max_ratio``) smaller."""
    return (ratio <= max_ratio) & (ratio >= 1 / (smaller_ratio or max_ratio))


def _cue_distance(
    det_cxcywh: np.ndarray, warped_cxcywh: np.ndarray, exits: np.ndarray, camera_xy: np.ndarray | None
) -> np.ndarray:
    """(T, D) px from each detection centre to each track's nearest cue (exit point, warped
    prediction, camera-fixed coast); inf where a track has none."""
    d_world = np.linalg.norm(det_cxcywh[None, :, :2] - warped_cxcywh[:, None, :2], axis=2)
    d_exit = np.linalg.norm(det_cxcywh[None, :, :2] - exits[:, None, :2], axis=2)
    dist = np.fmin(d_world, d_exit)
    if camera_xy is not None:
        d_cam = np.linalg.norm(det_cxcywh[None, :, :2] - camera_xy[:, None, :2], axis=2)
        dist = np.fmin(dist, d_cam)
    dist[np.isnan(dist)] = np.inf
    return dist


def lone_swept_pairs(
    det_cxcywh: np.ndarray,
    warped_cxcywh: np.ndarray,
    exits: np.ndarray,
    image_size: tuple[int, int],
    swept_gates: np.ndarray,
    taken: list[tuple[int, int]],
    max_size_ratio: float,
    camera_xy: np.ndarray | None = None,
    smaller_size_ratio: float = 0.0,
) -> list[tuple[int, int]]:
    """Pairs (track row, detection row) that the ordinary gates missed but the gates widened by the
    camera's sweep since exit (``swept_gates``, fractions of the diagonal, per track) admit, where
    the pair is unambiguous: the detection's only candidate within its widened gate and size gate,
    and the track's only such detection. Rows and columns in ``taken`` are out.

    A carried exit point drifts with the error of every homography it went through; a wider gate
    finds it, but is no ground for choosing between two targets, so only a lone candidate is taken."""
    if not len(det_cxcywh) or not len(exits):
        return []
    dist = _cue_distance(det_cxcywh, warped_cxcywh, exits, camera_xy) / float(np.hypot(*image_size))
    ratio = _size_ratio(det_cxcywh, exits)
    ok = (dist <= swept_gates[:, None]) & _sizes_fit(ratio, max_size_ratio, smaller_size_ratio)
    rows = {r for r, _ in taken}
    cols = {c for _, c in taken}
    pairs = []
    for c in range(ok.shape[1]):
        if c in cols:
            continue
        cand = np.flatnonzero(ok[:, c])
        if len(cand) != 1 or int(cand[0]) in rows:
            continue
        r = int(cand[0])
        if ok[r].sum() == 1:
            pairs.append((r, c))
    return pairs


def match_reentries(
    det_cxcywh: np.ndarray,
    warped_cxcywh: np.ndarray,
    exits: np.ndarray,
    image_size: tuple[int, int],
    max_dist: float | np.ndarray,
    max_size_ratio: float = 3.0,
    camera_xy: np.ndarray | None = None,
    appearance: tuple[np.ndarray, np.ndarray, float] | None = None,
    appearance_spread: np.ndarray | None = None,
    appearance_separation: float = 0.0,
    size_weight: float = 0.0,
    smaller_size_ratio: float = 0.0,
) -> list[tuple[int, int]]:
    """Pairs (exited track row, detection row) by the Hungarian method.

    The distance is the smallest of detection centre to exit point (camera-fixed), to the warped
    prediction (world-fixed) and to the camera-fixed coast when given, over the image diagonal, at
    most ``max_dist``; sizes must agree with the size at exit within ``max_size_ratio`` (the warped box
    is no guide: a sharp turn stretches it).

    Args:
        det_cxcywh: (D, 4) candidate detections.
        warped_cxcywh: (T, 4) the exited tracks' predictions in this frame (a NaN centre: behind the
            camera, comes back only at its exit point).
        exits: (T, 4) their :data:`ExitPoint` rows.
        image_size: (width, height).
        max_dist: gate, fraction of the image diagonal: one for all tracks or one per track (T,).
        max_size_ratio: gate on sqrt(area) ratio, either way.
        smaller_size_ratio: a detection may be this many times smaller than the size at exit (a
            target coming back into view, or detected in part, shows a part of itself; 0:
            ``max_size_ratio``).
        camera_xy: (T, 2) where each track's image velocity at loss has carried it (NaN: none).
        appearance: (track appearances (T, C), detection appearances (D, C), weight): a pair's cost
            grows by ``weight`` times how much farther its appearance is than the detection's
            best-matching candidate within the gates (NaN rows: unknown, no cost).
        appearance_spread: (T,) how much each track's appearance varies from detection to detection
            (the norm of its per-channel standard deviation; NaN: not known yet). A candidate pays
            for its appearance only when its mean lies farther than ``appearance_separation`` times
            the two spreads from the best-matching candidate's: two targets whose looks overlap are
            told apart by position alone. None: every pair of candidates counts as distinguishable.
        appearance_separation: see ``appearance_spread``.
        size_weight: a pair's cost grows by this times how much worse the detection's size fits the
            track's size at exit (|log| of the square root of the area ratio) than it fits the
            best-fitting candidate's within the gates: a tie-breaker, like the appearance (0: off).
    """
    cost = _cue_distance(det_cxcywh, warped_cxcywh, exits, camera_xy) / float(np.hypot(*image_size))
    gate = np.broadcast_to(np.asarray(max_dist, dtype=float).reshape(-1, 1), cost.shape)
    ratio = _size_ratio(det_cxcywh, exits)
    cost[~_sizes_fit(ratio, max_size_ratio, smaller_size_ratio)] = 1e6
    if size_weight > 0:
        # Two targets that left by one edge may differ in size where their looks do not. As with the
        # appearance below, a candidate pays only for fitting worse than the best-fitting one in the
        # gates, so a sole candidate is never vetoed by its size.
        d_size = np.abs(np.log(ratio))
        _, best_size = _best_gated(d_size, cost <= gate)
        worse = np.where(np.isfinite(best_size)[None, :], d_size - best_size[None, :], 0.0)
        cost = cost + size_weight * worse.clip(min=0.0)
    if appearance is not None:
        # A candidate pays for how much worse it matches in appearance than the best-matching candidate
        # still in the gates: it only breaks ties between candidates, and an unknown appearance (NaN)
        # costs nothing.
        trk, det, weight = appearance
        d_app = np.linalg.norm(trk[:, None, :] - det[None, :, :], axis=2)
        in_gate = (cost <= gate) & ~np.isnan(d_app)
        best, _ = _best_gated(d_app, in_gate)  # per detection, the gated candidate that looks likest
        cols = np.arange(cost.shape[1])
        penalty = np.nan_to_num(d_app - d_app[best, cols][None, :], nan=0.0).clip(min=0.0)
        penalty[:, ~in_gate.any(axis=0)] = 0.0
        if appearance_spread is not None:
            # The looks of two targets whose running means lie within their own scatter of each other
            # say nothing about which is which (a drone's contrast wanders 0.1-0.3 between sky and
            # ground, about what separates two drones of one scenario).
            apart = np.linalg.norm(trk[:, None, :] - trk[None, :, :], axis=2)
            spreads = appearance_spread[:, None] + appearance_spread[None, :]
            told_apart = apart > appearance_separation * spreads
            penalty = np.where(told_apart[:, best], penalty, 0.0)
        cost = cost + weight * penalty
    # Gated per track (re-entry and re-find differ): cost over gate is <= 1 for an allowed pair.
    matches, _, _ = linear_assignment(cost / gate, 1.0, most_matches=True)
    return matches
