"""One BYTE association stage: the cost of every track/detection pair and the assignment.

The cost averages 1 - IoU with the centre distance normalised by the box diagonal (floored at
``cost.distance_min_px``, saturating at 1), which keeps small, non-overlapping boxes associable. A
track can be priced at several predicted boxes (its hypotheses) and takes the cheapest:

- ``world``: the Kalman prediction carried into this image by the camera motion (a world-fixed
  target);
- ``camera``: the same prediction without the camera motion (a target the camera follows), when the
  motion policy keeps it;
- ``still``: for a lost track, where it was last seen (size memory policy), at a penalty; for a
  track that left the view, the camera-fixed point where it left (re-entry policy), at none.

With size memory a pair pays the worse of the box at the predicted size and the same box at the
track's median recent size. Pairs over the stage's threshold
are worth as much as leaving both unmatched (ByteTrack's ``lap.lapjv(cost_limit=thresh)``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from perception.tracking.costs import association_cost, linear_assignment
from perception.tracking.state import TrackRecord

Matches = list[tuple[int, int]]  # (track index, detection index)


@dataclass
class Predictions:
    """This frame's predicted boxes of every track (row-aligned with the tracker's records)."""

    world: np.ndarray  # (N, 4) xyxy, carried by the camera motion
    camera: np.ndarray | None = None  # (N, 4) xyxy without the camera motion, when kept
    memory_wh: np.ndarray | None = None  # (N, 2) median recent size per track, NaN where too few
    memory_max_size_ratio: float = 0.0  # gate against memory_wh, sqrt-area ratio either way (0: none)
    still: dict[int, np.ndarray] = field(default_factory=dict)  # lost track -> box where last seen
    still_penalty: float = 0.0
    edge: set[int] = field(default_factory=set)  # lost tracks whose still box is where they left: no penalty
    edge_max_size_ratio: float = 0.0  # size gate of the edge boxes, either way (0: none)
    edge_side: dict[int, int] = field(default_factory=dict)  # edge track -> side its gate compares (0 w, 1 h)
    exited: set[int] = field(default_factory=set)  # lost tracks that left the view and wait to come back
    exited_gate_px: float = np.inf  # how far from a detection an exited track's box may be to claim it
    used_camera: set[int] = field(default_factory=set)  # tracks matched on the camera hypothesis
    used_still: set[int] = field(default_factory=set)  # tracks matched on the still hypothesis


def associate(
    preds: Predictions,
    tracks: list[TrackRecord],
    track_idx: list[int],
    det_boxes: np.ndarray,
    det_idx: np.ndarray | list[int],
    thresh: float,
    distance_min_px: float,
    new_track_distance_scale: float,
    lost_penalty: float = 0.0,
) -> tuple[Matches, list[int], list[int]]:
    """Match ``track_idx`` to ``det_idx`` at cost <= ``thresh``: (matches, unmatched tracks, unmatched
    detections); the hypothesis each match used is noted in ``preds``."""
    det_idx = list(det_idx)
    if not track_idx or not det_idx:
        return [], list(track_idx), det_idx
    dets = _rows(det_boxes, det_idx)
    n = len(track_idx)
    ti = track_idx if n == len(preds.world) and track_idx == list(range(n)) else np.array(track_idx)
    # Every hypothesis's boxes go through one cost call (its Python overhead, not the arithmetic,
    # dominates at these sizes): world-fixed, camera-fixed, both again at the remembered sizes, and
    # the lost tracks' still boxes.
    hyps = [_rows(preds.world, ti)] + ([_rows(preds.camera, ti)] if preds.camera is not None else [])
    # Blocks as (4, rows) coordinate rows: numpy's per-call cost is lowest on contiguous rows.
    blocks = [h.T for h in hyps]
    known, nk = None, 0
    if preds.memory_wh is not None:
        wh = _rows(preds.memory_wh, ti)
        known = ~np.isnan(wh[:, 0])
        nk = int(np.count_nonzero(known))
        if nk:
            some = nk < n  # else the usual case: no boolean selection needed
            half = np.divide((wh[known] if some else wh).T, 2, order="C")
            for h in hyps:
                ht = (h[known] if some else h).T
                centre = np.add(ht[:2], ht[2:], order="C")
                centre /= 2
                blocks.append(np.concatenate([centre - half, centre + half]))
        else:
            known = None
    rows = [r for r, i in enumerate(track_idx) if i in preds.still] if preds.still else []
    if rows:
        blocks.append(np.array([preds.still[track_idx[r]] for r in rows]).T)
    # A track matched once has no velocity yet, so its next box may be anywhere its first motion
    # takes it; the distance floor goes with each block's rows.
    young_px = distance_min_px * new_track_distance_scale
    floor = np.array([young_px if tracks[i].hits <= 1 else distance_min_px for i in track_idx])
    floors = [floor] * len(hyps)
    if known is not None:
        floors += [floor if nk == n else floor[known]] * len(hyps)
    if rows:
        floors.append(floor[rows])
    c_all = association_cost(np.concatenate(blocks, axis=1).T, dets, "iou+distance", np.concatenate(floors))
    costs = [c_all[k * n : (k + 1) * n] for k in range(len(hyps))]
    off = len(hyps) * n
    if known is not None:  # size memory: a pair pays the worse of the two sizes
        for c in costs:
            if nk == n:
                np.maximum(c, c_all[off : off + nk], out=c)
            else:
                c[known] = np.maximum(c[known], c_all[off : off + nk])
            off += nk
    cost, camera_better = costs[0], None
    if len(costs) > 1:  # match on the cheaper of the two predictions
        camera_better = costs[1] < cost
        cost = np.minimum(cost, costs[1])
    still_better = None
    if rows:  # lost tracks: also where they were last seen
        cost_still = np.full_like(cost, np.inf)
        penalty = [0.0 if track_idx[r] in preds.edge else preds.still_penalty for r in rows]
        cost_still[rows] = np.array(penalty)[:, None] + c_all[off : off + len(rows)]
        if preds.edge and preds.edge_max_size_ratio > 0:
            _gate_edge_sizes(cost_still, rows, track_idx, preds, dets)
        still_better = cost_still < cost
        cost = np.minimum(cost, cost_still)
    if known is not None and preds.memory_max_size_ratio > 0:
        _gate_memory_sizes(cost, wh, known, dets, preds.memory_max_size_ratio)
    if lost_penalty > 0:
        lost = [tracks[i].time_since_update > 0 for i in track_idx]
        if any(lost):
            cost = cost + lost_penalty * np.array(lost)[:, None]
    m, ur, uc = linear_assignment(cost, thresh)
    if still_better is not None or camera_better is not None:
        for r, c in m:
            if still_better is not None and still_better[r, c]:
                preds.used_still.add(track_idx[r])
            elif camera_better is not None and camera_better[r, c]:
                preds.used_camera.add(track_idx[r])
    return (
        [(track_idx[r], det_idx[c]) for r, c in m],
        [track_idx[r] for r in ur],
        [det_idx[c] for c in uc],
    )


def _gate_memory_sizes(
    cost: np.ndarray, wh: np.ndarray, known: np.ndarray, dets: np.ndarray, k: float
) -> None:
    """Close every hypothesis of a track with a remembered size (rows ``known`` of ``wh``) to
    detections whose sqrt-area is not within a factor ``k`` of it."""
    mem = wh[known]
    area_t = np.maximum(mem[:, 0] * mem[:, 1], 1e-6)
    area_d = (dets[:, 2] - dets[:, 0]) * (dets[:, 3] - dets[:, 1])
    out = ~_within_area_ratio(area_d[None, :] / area_t[:, None], k)
    _close(cost, known.nonzero()[0], out)


def _gate_edge_sizes(cost_still: np.ndarray, rows: list[int], track_idx, preds: Predictions, dets) -> None:
    """Close the edge box of an exited track to a detection whose size is not within
    ``preds.edge_max_size_ratio`` of the size it left with, when another exited track's box within
    ``preds.exited_gate_px`` fits that detection's size (sqrt of the area) within the same factor:
    of two targets that left by one edge, the one of the newcomer's size is the likelier to be back,
    and position alone would hand the ID to the other. A sole candidate is never vetoed by its size,
    since a target entering the view shows a part of itself. The side compared is the one along the
    edge (``preds.edge_side``): the border cuts the other while the target enters."""
    edge_rows = [r for r in rows if track_idx[r] in preds.edge]
    if not edge_rows or len(preds.exited) < 2:
        return
    k = preds.edge_max_size_ratio
    still = np.array([preds.still[track_idx[r]] for r in edge_rows])
    side = np.array([preds.edge_side.get(track_idx[r], 1) for r in edge_rows])
    size_t = np.maximum(np.take_along_axis(still[:, 2:] - still[:, :2], side[:, None], axis=1), 1e-6)
    d_wh = dets[:, 2:] - dets[:, :2]  # (M, 2)
    ratio = d_wh[:, side].T / size_t  # (edge rows, M)
    out = (ratio > k) | (ratio < 1.0 / k)
    if not out.any():
        return
    # Which exited tracks' boxes fit each detection's size, within the heir match's gate: every one,
    # also those outside this stage (one already claimed by a newborn heir is the likelier owner).
    lost = [i for i in preds.still if i in preds.exited]
    boxes = np.array([preds.still[i] for i in lost])
    area_t = np.maximum((boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1]), 1e-6)
    sized = _within_area_ratio((d_wh[:, 0] * d_wh[:, 1])[None, :] / area_t[:, None], k)
    gap = np.hypot(
        (boxes[:, 0, None] + boxes[:, 2, None]) / 2 - (dets[None, :, 0] + dets[None, :, 2]) / 2,
        (boxes[:, 1, None] + boxes[:, 3, None]) / 2 - (dets[None, :, 1] + dets[None, :, 3]) / 2,
    )
    fits = sized & (gap <= preds.exited_gate_px)  # (exited tracks, M)
    own = np.array([lost.index(track_idx[r]) for r in edge_rows])
    others_fit = fits.sum(axis=0)[None, :] - fits[own]  # (edge rows, M)
    _close(cost_still, edge_rows, out & (others_fit > 0))


def _within_area_ratio(area_ratio: np.ndarray, k: float) -> np.ndarray:
    """Where an area ratio is within ``k`` squared either way: sizes (sqrt of the area) within ``k``."""
    return (area_ratio <= k * k) & (area_ratio >= 1.0 / (k * k))


def _close(cost: np.ndarray, rows, out: np.ndarray) -> None:
    """Set ``cost[rows]`` to inf where ``out`` (rows x columns) is true."""
    if out.any():
        block = cost[rows]
        block[out] = np.inf
        cost[rows] = block


def _rows(a: np.ndarray, idx) -> np.ndarray:
    """``a[idx]``, or ``a`` itself when ``idx`` is the list of all its rows in order (the usual case:
    every track or every detection), which saves the gather; callers never write into the result."""
    if isinstance(idx, list) and len(idx) == len(a) and idx == list(range(len(a))):
        return a
    return a[idx]
