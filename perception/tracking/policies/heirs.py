"""Heirs: newborn tracks that come back as a lost track waiting for one (re-find or re-entry).

A new track paired here with a waiting track claims it; once confirmed it takes over its ID (the
core does the hand-over). A claim that dies tentative leaves the waiting track free again. The
pairing (:func:`perception.tracking.policies.heir_match.match_reentries`) uses the re-entry
section's tie-breakers for both kinds of waiting track, each within its own gate.
"""

from __future__ import annotations

import numpy as np

from perception.tracking.association import Predictions
from perception.tracking.config import ReentryConfig, RefindConfig
from perception.tracking.policies.heir_match import lone_swept_pairs, match_reentries
from perception.tracking.policies.reentry import ReentryPolicy
from perception.tracking.policies.refind import RefindPolicy
from perception.tracking.state import TrackRecord, xyxy_to_cxcywh
from perception.types import TrackState


class HeirMatcher:
    """Pairs newborn detections with the lost tracks waiting for an heir."""

    def __init__(self, reentry: ReentryPolicy, refind: RefindPolicy) -> None:
        self.reentry = reentry
        self.refind = refind
        self._settling = False

    def note_view(self, settling: bool) -> None:
        """Whether this frame's view is still settling after a jump (set before the matching)."""
        self._settling = settling

    @property
    def _cfg(self) -> ReentryConfig:
        return self.reentry.cfg

    @property
    def _refind_cfg(self) -> RefindConfig:
        return self.refind.cfg

    def match(
        self,
        tracks: list[TrackRecord],
        preds: Predictions,
        boxes: np.ndarray,
        embs: list[np.ndarray | None],
        new: list[int],
        image_size: tuple[int, int] | None,
        dead: set[int],
        clock: float,
    ) -> dict[int, TrackRecord]:
        """{detection index: waiting record} for the detections ``new`` that come back as one (``embs``:
        the appearance of every detection of the frame, None where unknown); the records are marked
        claimed."""
        if not new or image_size is None:
            return {}
        cand = [
            i
            for i, t in enumerate(tracks)
            if t.state is TrackState.LOST and t.exit.point is not None and not t.claimed and i not in dead
        ]
        if not cand:
            return {}
        cfg = self._cfg
        exits = np.array([tracks[i].exit.point for i in cand], dtype=float)
        for r, i in enumerate(cand):  # long gone: only where the camera motion carries it
            if self.reentry.camera_cue_expired(tracks[i], clock):
                exits[r, :2] = np.nan
        gates = np.array(
            [self._refind_cfg.max_dist if tracks[i].exit.in_view else cfg.max_dist for i in cand]
        )
        world = xyxy_to_cxcywh(preds.world[cand])
        camera = np.full((len(cand), 2), np.nan)
        for r, i in enumerate(cand):
            t = tracks[i]
            if t.exit.ray_refuted:
                world[r, :2] = np.nan
            elif t.exit.ray is not None:  # behind the camera (w <= 0): no world position in this image
                ray = t.exit.ray
                world[r, :2] = ray[:2] / ray[2] if ray[2] > 1e-9 else np.nan
            if t.exit.in_view and t.motion.img_track:
                camera[r] = self.refind.camera_coast(t, clock)
        appearance, spread = None, None
        # A box smeared by a sliding view has a contrast that says little about which track it is.
        if cfg.appearance_weight > 0 and (cfg.appearance_while_settling or not self._settling):
            det_app = [embs[d] for d in new]
            trk_app = [tracks[i].memory.appearance for i in cand]
            n_ch = next((len(a) for a in det_app + trk_app if a is not None), 0)
            if n_ch:
                da = np.array([a if a is not None else np.full(n_ch, np.nan) for a in det_app], dtype=float)
                ta = np.array([a if a is not None else np.full(n_ch, np.nan) for a in trk_app], dtype=float)
                appearance = (ta, da, cfg.appearance_weight)
                spread = np.array([tracks[i].memory.appearance_spread() for i in cand])
        new_cxcywh = xyxy_to_cxcywh(boxes[new])
        pairs = match_reentries(
            new_cxcywh,
            world,
            exits,
            image_size,
            gates,
            max_size_ratio=cfg.max_size_ratio,
            camera_xy=camera,
            appearance=appearance,
            appearance_spread=spread if cfg.appearance_separation > 0 else None,
            appearance_separation=cfg.appearance_separation,
            size_weight=cfg.size_weight,
            smaller_size_ratio=cfg.smaller_size_ratio,
        )
        if cfg.gate_per_sweep > 0:
            swept = np.array([0.0 if tracks[i].exit.in_view else tracks[i].exit.swept for i in cand])
            pairs += lone_swept_pairs(
                new_cxcywh,
                world,
                exits,
                image_size,
                gates + cfg.gate_per_sweep * swept,
                pairs,
                cfg.max_size_ratio,
                camera,
                cfg.smaller_size_ratio,
            )
        out = {}
        for r, c in pairs:
            rec = tracks[cand[r]]
            rec.claimed = True
            out[new[c]] = rec
        return out

    def retry(
        self,
        tracks: list[TrackRecord],
        preds: Predictions,
        boxes: np.ndarray,
        embs: list[np.ndarray | None],
        matched: list[tuple[int, int]],
        image_size: tuple[int, int] | None,
        clock: float,
    ) -> None:
        """Match the detections of tentative tracks without a claim against the waiting tracks again,
        before they are confirmed (a first box smeared by a sliding view, or cut by the border, is a
        poor guide to which track came back)."""
        open_ = [(i, d) for i, d in matched if tracks[i].heir_of is None]
        if not open_:
            return
        by_det = {d: i for i, d in open_}
        for d, rec in self.match(tracks, preds, boxes, embs, list(by_det), image_size, set(), clock).items():
            tracks[by_det[d]].heir_of = rec
