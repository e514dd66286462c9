"""Size and appearance memory: what a track looked like over its recent matched detections.

The Kalman size follows every matched box, so a few frames on a merged detection (two targets seen
as one box) or a tumbling target inflate or collapse it until it fits any box; the median of the
recent detections does not. With ``size`` on, a pair is priced against the predicted box and against
the same box at that median size and pays the worse (:mod:`perception.tracking.association`).
With ``still_hypothesis`` a lost track is also sought where it was last
seen, carried into the current image by the camera motion: a target that stopped while missed is not
where its stale velocity says. Each detection's contrast against its surroundings
(``Detection.embedding``) is folded into a running mean and spread, which re-entry uses to tell
candidates apart; boxes the border cuts are left out (their ring is cut off too).
"""

from __future__ import annotations

import math
from itertools import chain

import numpy as np

from perception.tracking.association import Predictions
from perception.tracking.config import MemoryConfig
from perception.tracking.motion import HomographyTransformation
from perception.tracking.state import Memory, TrackRecord, cut_by_border
from perception.types import Detection, TrackState

_LOST = TrackState.LOST  # looked up once: enum class attributes are slow


class MemoryPolicy:
    """Fills the memory hypotheses of a frame's predictions and folds matches into the memory."""

    def __init__(self, cfg: MemoryConfig) -> None:
        self.cfg = cfg

    def looks(self, dets: list[Detection], boxes: np.ndarray, image_size) -> list[np.ndarray | None]:
        """The appearance each detection adds to its track: none from a box the frame's border cuts."""
        tol = self.cfg.appearance_border_px
        if tol > 0 and image_size is not None and len(boxes):
            # Usually no box is near the border: four reductions say so (a NaN fails them too, and
            # takes the box-by-box test).
            left, top = np.minimum.reduce(boxes[:, :2], axis=0).tolist()
            right, bottom = np.maximum.reduce(boxes[:, 2:], axis=0).tolist()
            w, h = image_size
            if left > tol and top > tol and right < w - tol and bottom < h - tol:
                return [d.embedding for d in dets]
        cut = cut_by_border(boxes, image_size, tol).any(axis=1).tolist()
        return [None if c else d.embedding for d, c in zip(dets, cut, strict=True)]

    def prepare(
        self,
        preds: Predictions,
        tracks: list[TrackRecord],
        means: np.ndarray,
        motion: HomographyTransformation | None,
    ) -> None:
        """Fill ``preds`` with every track's remembered size and the lost tracks' still boxes, after
        carrying the last-seen points into the current image."""
        cfg = self.cfg
        if not cfg.size and not cfg.still_hypothesis:
            return
        n = len(tracks)
        # fromiter over the floats: np.array of a list of tuples costs twice as much.
        mem = np.fromiter(chain.from_iterable(t.memory.wh for t in tracks), float, 2 * n).reshape(n, 2)
        if cfg.size:
            preds.memory_wh = mem
            preds.memory_max_size_ratio = cfg.max_size_ratio
        if not cfg.still_hypothesis:
            return
        preds.still_penalty = cfg.still_penalty
        if motion is not None:
            seen = [i for i, t in enumerate(tracks) if t.motion.last_seen is not None]
            if seen:
                pts = motion.warp_points(np.array([tracks[i].motion.last_seen for i in seen], dtype=float))
                for i, p in zip(seen, pts.tolist(), strict=True):
                    tracks[i].motion.last_seen = (p[0], p[1])
        for i, t in enumerate(tracks):
            if t.state is _LOST and t.motion.last_seen is not None:
                sized = not math.isnan(t.memory.wh[0])
                preds.still[i] = _still_box(t.motion.last_seen, None if sized else means[i], t)

    @staticmethod
    def on_matches(tracks: list[TrackRecord], boxes: list[list[float]], looks: list) -> None:
        """Fold each matched detection's size (of its (cx, cy, w, h) box) and look (None: none)
        into its track's memory."""
        with_look = [k for k, look in enumerate(looks) if look is not None]
        if with_look:
            Memory.add_appearances([tracks[k].memory for k in with_look], [looks[k] for k in with_look])
        for t, (_, _, w, h) in zip(tracks, boxes, strict=True):
            t.memory.add_size(w, h)


def _still_box(seen: tuple[float, float], mean: np.ndarray | None, t: TrackRecord) -> np.ndarray:
    """:func:`means_to_xyxy` of the last-seen centre at the remembered size (``mean``'s where there is
    none), in plain floats: the same operations on one box, without numpy's per-call cost."""
    cx, cy = seen
    w, h = t.memory.wh if mean is None else (float(mean[2]), float(mean[3]))
    hw, hh = max(w, 1.0) / 2, max(h, 1.0) / 2  # max keeps a NaN size NaN, as np.maximum does
    return np.array([cx - hw, cy - hh, cx + hw, cy + hh])
