"""Lone low-score match: a confirmed track the low stage left unmatched takes a leftover low-score box
at a looser cost when neither has any other candidate.

BYTE's low stage matches at a tight threshold because low-score boxes are where clutter and a
neighbour's fragments are. A small target that turns sharply (a bird, a drone dodging) leaves its
Kalman prediction a box or more behind, and its box scores low in the same frames: the tight gate
misses it, the track is lost and coasts on the stale velocity, and the target comes back under a new
ID. Whether the looser gate is safe depends on ambiguity, not on the distance alone: where two
targets meet, the box a track would take at the looser cost is often its neighbour's. So a pair is
taken at up to ``thresh`` only when the box is the track's one detection within ``thresh`` (of all
the frame's high and low boxes) and no other track's prediction lies within ``thresh`` of the box.
"""

from __future__ import annotations

import numpy as np

from perception.tracking.association import Matches
from perception.tracking.costs import iou_distance_cost
from perception.tracking.state import TrackRecord
from perception.types import TrackState

_TENTATIVE = TrackState.TENTATIVE


def lone_matches(
    world: np.ndarray,
    tracks: list[TrackRecord],
    pool: list[int],
    boxes: np.ndarray,
    leftover: list[int],
    candidates: list[int],
    thresh: float,
    distance_min_px: float,
) -> tuple[Matches, list[int], list[int]]:
    """Pairs (track of ``pool``, detection of ``leftover``) at cost <= ``thresh`` that are each other's
    only candidate: (matches, tracks of ``pool`` left, detections of ``leftover`` left).

    Args:
        world: (N, 4) predicted boxes of every track.
        tracks: every track, row-aligned with ``world``.
        pool: the confirmed tracks still unmatched.
        boxes: (D, 4) boxes of the frame's detections.
        leftover: the low-score detections nobody took.
        candidates: every detection a track could take this frame (high and low).
        thresh: the looser cost; 0 turns the rule off.
        distance_min_px: the pair cost's distance floor.
    """
    if thresh <= 0 or not pool or not leftover:
        return [], pool, leftover
    others = [i for i, t in enumerate(tracks) if t.state is not _TENTATIVE]
    near = iou_distance_cost(world[others], boxes[leftover], distance_min_px) <= thresh  # (O, L)
    claimed_by = near.sum(axis=0)  # tracks within reach of each leftover box
    reach = iou_distance_cost(world[pool], boxes[candidates], distance_min_px) <= thresh  # (P, C)
    row_of = {i: r for r, i in enumerate(others)}
    out: Matches = []
    for p, i in enumerate(pool):
        if np.count_nonzero(reach[p]) != 1:
            continue
        mine = np.flatnonzero(near[row_of[i]])
        if len(mine) == 1 and claimed_by[mine[0]] == 1:
            out.append((i, leftover[int(mine[0])]))
    if not out:
        return out, pool, leftover
    tracks_in, dets_in = {i for i, _ in out}, {d for _, d in out}
    return out, [i for i in pool if i not in tracks_in], [d for d in leftover if d not in dets_in]
