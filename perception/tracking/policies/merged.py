"""Merged-box policy (part of re-find): a track lost inside a neighbour's box rides with it, and takes a
box back when the pair parts, by how the two moved before they met.

Two targets that meet in the image (a crossing, a collision) are often detected as one box for a few
frames. BYTE gives that box to one track. The other is lost and coasts on its old velocity, away from
where its target is. When the box parts again, the holder takes whichever part its prediction is
nearer, which is a coin toss because the merged box's centre lies between the two targets. So the IDs
are swapped half the time, and the coasting track is far from the part that is left.

This policy keeps the lost one with the holder:

- **inside**: a confirmed track just lost whose predicted box lies mostly (``min_cover``) inside the
  detection a neighbour took becomes its *member*. It leaves the ordinary association (so it cannot
  take the shared box back and forth with the holder), and rides at the holder's centre with the
  holder's velocity (so its re-find cue is where the pair is).
- **parting**: when boxes nobody took appear by the holder (within ``gate`` times the pair's sizes),
  the holder and its members share the holder's box and those boxes. Each is predicted at the pair's
  centre plus its own velocity from before the meeting, relative to the pair's mean velocity, times
  the time since. Targets that meet keep their relative motion, so the one that came from the left
  leaves on the right after a crossing. The assignment is the Hungarian method over those distances
  plus ``size_weight`` times each box's size mismatch to the track's own before the meeting.
- **release**: after ``max_s``, or when the holder is lost, a member waits as an ordinary lost track
  where the pair was (re-find's heirs can still take its ID).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from scipy.optimize import linear_sum_assignment

from perception.tracking.config import MergedConfig
from perception.tracking.state import MergeState, TrackRecord, xyxy_to_cxcywh
from perception.types import TrackState

Matches = list[tuple[int, int]]
# The tracker's records, Kalman means and covariances and this frame's predicted boxes, row-aligned.
Rows = tuple[list[TrackRecord], np.ndarray, np.ndarray, np.ndarray]


class FrameDetections(Protocol):
    """What the policy reads of the tracker's frame."""

    boxes: np.ndarray  # (D, 4) xyxy of every detection
    scores: np.ndarray  # (D,)
    low: list[int]  # the low-score detections no confirmed track took


class MergedPolicy:
    """Members inside a neighbour's box: who goes inside, where they ride, and the parting."""

    def __init__(self, cfg: MergedConfig, high_thresh: float) -> None:
        self.cfg = cfg
        self.high_thresh = high_thresh  # a holder's box left by the pair returns to the births if high

    @property
    def enabled(self) -> bool:
        return self.cfg.enabled

    def note(
        self,
        tracks: list[TrackRecord],
        means: np.ndarray,
        pred_boxes: np.ndarray,
        matched: Matches,
        lost_now: list[int],
        boxes: np.ndarray,
        clock: float,
    ) -> None:
        """Tracks ``lost_now`` whose predicted box lies mostly inside a detection that a neighbour took
        (``matched``) become that neighbour's members."""
        if not self.cfg.enabled or not lost_now or not matched:
            return
        for i in lost_now:
            p = pred_boxes[i]
            area = max((p[2] - p[0]) * (p[3] - p[1]), 1e-9)
            best, holder = self.cfg.min_cover, None
            for j, d in matched:
                h = tracks[j]
                if h.merge is not None or h.state is TrackState.TENTATIVE:
                    continue
                b = boxes[d]
                iw = min(p[2], b[2]) - max(p[0], b[0])
                ih = min(p[3], b[3]) - max(p[1], b[1])
                cover = max(iw, 0.0) * max(ih, 0.0) / area
                if cover >= best:
                    best, holder = cover, j
            if holder is not None:
                tracks[i].merge = MergeState(
                    tracks[holder], clock, (float(means[i, 4]), float(means[i, 5])),
                    (float(means[holder, 4]), float(means[holder, 5])),
                    _typical_size(tracks[i], means[i]), _typical_size(tracks[holder], means[holder]),
                )  # fmt: skip

    def part(
        self, rows: Rows, matched: Matches, left_high: list[int], frame: FrameDetections, clock: float
    ) -> tuple[Matches, list[int]]:
        """Where boxes nobody took (``left_high``, and ``frame.low`` from ``min_score``) appear by a
        holder of members, share them and the holder's own box among the pair by their motion before
        they met. Returns the matches and the high boxes still left; the low ones taken leave
        ``frame.low``. The states of the tracks that part restart on their boxes at the pair's
        velocity."""
        groups = self._groups(rows[0], clock) if self.cfg.enabled else None
        if not groups:  # nobody rides inside a neighbour's box: the usual frame
            return matched, left_high
        free = left_high + [d for d in frame.low if frame.scores[d] >= self.cfg.min_score]
        matched, taken, freed = self._part(rows, groups, matched, free, frame.boxes, clock)
        if taken or freed:
            back = [d for d in freed if frame.scores[d] >= self.high_thresh]
            left_high = sorted([d for d in left_high if d not in taken] + back)
            frame.low = [d for d in frame.low if d not in taken]
        return matched, left_high

    def _part(
        self,
        rows: Rows,
        groups: dict[int, list[int]],
        matched: Matches,
        free: list[int],
        boxes: np.ndarray,
        clock: float,
    ) -> tuple[Matches, set[int], set[int]]:
        """:meth:`part` of each holder's ``groups`` (holder row -> member rows) over the ``free``
        boxes: the matches, the free boxes taken, and holders' own boxes that none of their pair
        took."""
        tracks, means, covs, pred_boxes = rows
        taken: set[int] = set()
        freed: set[int] = set()
        if not free:
            return matched, taken, freed
        det_of = dict(matched)
        for j, members in groups.items():
            group = [j, *members]
            c = (pred_boxes[j, :2] + pred_boxes[j, 2:]) / 2
            reach = self.cfg.gate * sum(_larger_side(tracks[k], means[k]) for k in group)
            own = det_of.get(j)
            cand = []
            for d in free:
                if d not in taken and np.hypot(*((boxes[d, :2] + boxes[d, 2:]) / 2 - c)) <= reach:
                    cand.append(d)
            if not cand:
                continue
            if own is not None:
                cand = [own, *cand]
            centres = (boxes[cand, :2] + boxes[cand, 2:]) / 2
            expected = np.array(self._momentum(tracks, group, c, clock))
            # Distance from where each is expected, in units of the gate, and how far each box's
            # size is from each one's own before the meeting (log ratio): a small target passing a
            # large one takes the small box whichever side it is on.
            cost = np.hypot(*(expected[:, None, :] - centres[None, :, :]).transpose(2, 0, 1)) / reach
            wh = boxes[cand, 2:] - boxes[cand, :2]
            box_size = np.sqrt(np.maximum(wh[:, 0] * wh[:, 1], 1e-9))
            own_size = np.array(self._sizes(tracks, group))
            cost += self.cfg.size_weight * np.abs(np.log(box_size[None, :] / own_size[:, None]))
            who, which = linear_sum_assignment(cost)
            got = {group[r]: cand[k] for r, k in zip(who.tolist(), which.tolist(), strict=True)}
            if got.get(j) == own and len(got) == 1:
                continue
            matched = [m for m in matched if m[0] != j]
            for k, d in got.items():
                matched.append((k, d))
                taken.add(d)
                if k != j or d != own:  # restart on its box, at the pair's velocity
                    means[k, :4] = xyxy_to_cxcywh(boxes[d])[0]
                    means[k, 4:6] = means[j, 4:6]
                    covs[k] = covs[j]
                tracks[k].merge = None
            if own is not None:
                taken.discard(own)
                if own not in got.values():
                    freed.add(own)
        return matched, taken, freed

    def follow(self, tracks: list[TrackRecord], means: np.ndarray, clock: float) -> None:
        """After the update: members ride at their holder's centre with its velocity, their re-find cue
        with them; one whose holder is gone or lost, or that has ridden ``max_s``, is released."""
        if not self.cfg.enabled:
            return
        row = None
        for i, t in enumerate(tracks):
            m = t.merge
            if m is None:
                continue
            if row is None:
                row = {id(x): k for k, x in enumerate(tracks)}
            j = row.get(id(m.holder))
            if j is None or m.holder.state is not TrackState.CONFIRMED or clock - m.since > self.cfg.max_s:
                t.merge = None
                continue
            means[i, :2] = means[j, :2]
            means[i, 4:6] = means[j, 4:6]
            if t.exit.point is not None:
                _, _, w, h = t.exit.point
                t.exit.point = (float(means[j, 0]), float(means[j, 1]), w, h)

    @staticmethod
    def _groups(tracks: list[TrackRecord], clock: float) -> dict[int, list[int]]:
        """holder row -> rows of its members that went inside before this frame."""
        groups: dict[int, list[int]] = {}
        row = None
        for i, t in enumerate(tracks):
            m = t.merge
            if m is None or m.since >= clock:
                continue
            if row is None:
                row = {id(x): k for k, x in enumerate(tracks)}
            j = row.get(id(m.holder))
            if j is not None:
                groups.setdefault(j, []).append(i)
        return groups

    @staticmethod
    def _sizes(tracks: list[TrackRecord], group: list[int]) -> list[float]:
        """Each one's typical size before the meeting: the holder's, then its members'."""
        return [tracks[group[1]].merge.holder_size] + [tracks[k].merge.size for k in group[1:]]

    @staticmethod
    def _momentum(
        tracks: list[TrackRecord], group: list[int], centre: np.ndarray, clock: float
    ) -> list[np.ndarray]:
        """Where each of the pair would be by its velocity before the meeting, relative to the pair's
        mean, from the pair's centre now."""
        since = min(tracks[k].merge.since for k in group[1:])
        return [centre + v * (clock - since) for v in MergedPolicy._relative_velocities(tracks, group)]

    @staticmethod
    def _relative_velocities(tracks: list[TrackRecord], group: list[int]) -> list[np.ndarray]:
        """Each one's velocity before the meeting less the pair's mean: the holder's, then its
        members'."""
        first = tracks[group[1]].merge
        vs = [np.array(first.holder_velocity)] + [np.array(tracks[k].merge.velocity) for k in group[1:]]
        mean = sum(vs) / len(vs)
        return [v - mean for v in vs]


def _typical_size(t: TrackRecord, mean: np.ndarray) -> float:
    """sqrt(w h) of a track's median recent size (its Kalman size before it has one)."""
    w, h = t.memory.wh
    if np.isnan(w):
        w, h = mean[2], mean[3]
    return float(np.sqrt(max(w * h, 1e-9)))


def _larger_side(t: TrackRecord, mean: np.ndarray) -> float:
    """The larger side of a track's typical recent size (its Kalman size before it has one)."""
    typical = t.memory.typical_size()
    w, h = typical if typical is not None else (mean[2], mean[3])
    return float(max(w, h))
