"""Own-box protection: a track does not take a look-alike's high-score box of another size when its
own box, scoring low this frame, is there.

BYTE matches the high-score detections first and the low ones only with the tracks left over. When
two targets fly close and a track's own detection dips under the high threshold while its
neighbour's scores high, the high stage hands the track the neighbour's box: the cheapest high box
is the only one it sees. A box of a very different size is the tell (the look-alike is nearer or
farther, or of another kind). After the high stage, a track whose matched box differs from its
expected size by more than ``own_box_ratio`` (square-root area, either way) gives it back when a
low-score box of its own size is cheaper for it; the low stage then matches it there and the high
box stays free for the track it belongs to, or a new one.
"""

from __future__ import annotations

import numpy as np

from perception.tracking.association import Matches, Predictions
from perception.tracking.costs import iou_distance_cost
from perception.tracking.state import TrackRecord
from perception.types import TrackState

_CONFIRMED = TrackState.CONFIRMED


def size_ratio(wh_a: np.ndarray, wh_b: np.ndarray) -> np.ndarray:
    """max(r, 1/r) of the square-root areas of (N, 2) sizes against (M, 2): (N, M)."""
    a = np.sqrt(np.maximum(wh_a[:, 0] * wh_a[:, 1], 1e-9))
    b = np.sqrt(np.maximum(wh_b[:, 0] * wh_b[:, 1], 1e-9))
    r = a[:, None] / b[None, :]
    return np.maximum(r, 1.0 / r)


def expected_sizes(preds: Predictions, rows: list[int]) -> np.ndarray:
    """(len(rows), 2) size each track expects: its remembered median size, else its prediction's."""
    box = preds.world[rows]
    wh = box[:, 2:] - box[:, :2]
    if preds.memory_wh is not None:
        mem = preds.memory_wh[rows]
        known = ~np.isnan(mem[:, 0])
        wh[known] = mem[known]
    return wh


def give_back(
    preds: Predictions,
    tracks: list[TrackRecord],
    matched: Matches,
    boxes: np.ndarray,
    low: list[int],
    ratio: float,
    low_thresh: float,
    distance_min_px: float,
) -> tuple[Matches, list[int], list[int]]:
    """Split the high stage's ``matched`` into (kept, tracks given back, detections given back).
    Only confirmed tracks give a box back: the low stage takes no other."""
    if ratio <= 0 or not matched or not low:
        return matched, [], []
    ti = [t for t, _ in matched]
    di = [d for _, d in matched]
    wh = expected_sizes(preds, ti)
    det_wh = boxes[di, 2:] - boxes[di, :2]
    a = np.sqrt(np.maximum(wh[:, 0] * wh[:, 1], 1e-9) / np.maximum(det_wh[:, 0] * det_wh[:, 1], 1e-9))
    confirmed = np.array([tracks[t].state is _CONFIRMED for t in ti])
    off = (np.maximum(a, 1.0 / a) > ratio) & confirmed
    if not np.count_nonzero(off):
        return matched, [], []
    rows = np.flatnonzero(off)
    sub_t = [ti[r] for r in rows]
    low_boxes = boxes[low]
    c_low = iou_distance_cost(preds.world[sub_t], low_boxes, distance_min_px)
    c_high = np.diagonal(iou_distance_cost(preds.world[sub_t], boxes[[di[r] for r in rows]], distance_min_px))
    fits = size_ratio(wh[rows], low_boxes[:, 2:] - low_boxes[:, :2]) <= ratio
    better = fits & (c_low <= low_thresh) & (c_low < c_high[:, None])
    back = {int(rows[k]) for k in np.flatnonzero(better.any(axis=1))}
    if not back:
        return matched, [], []
    kept = [m for k, m in enumerate(matched) if k not in back]
    for k in back:  # it was not matched on any hypothesis after all
        preds.used_camera.discard(ti[k])
        preds.used_still.discard(ti[k])
    return kept, [ti[k] for k in sorted(back)], [di[k] for k in sorted(back)]
