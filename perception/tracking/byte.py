"""BYTE multi-object tracker over the detections of one camera, with the camera motion injected.

:meth:`ByteTracker.update` is ByteTrack (Zhang et al., 2022), step by step:

1. predict every Kalman state to this frame's time;
2. warp it into the current image by the frame's camera motion (:mod:`perception.tracking.motion`:
   the tracker does not know whether the IMU, optical flow or both measured it);
3. associate the high-score detections with the confirmed and lost tracks;
4. associate the low-score detections with the confirmed tracks still unmatched;
5. associate the tentative tracks with the high detections nobody took;
6. update the matched tracks and mark the unmatched confirmed ones lost;
7. start tracks from the unmatched high detections and drop the dead.

The policies extend steps 2, 6 and 7 and can each be switched off in their config section:
size and appearance memory (:mod:`.policies.memory`), re-find of tracks lost in view
(:mod:`.policies.refind`), re-entry of tracks that left the view (:mod:`.policies.reentry`) and
births of persistent low-score detections (:mod:`.policies.births`). A newborn track near where a
lost one waits claims it and takes its ID once confirmed (:mod:`.policies.heirs`). After step 3 a
track whose own box scored low gives a look-alike's box of another size back to the low stage
(:mod:`.policies.own_box`). After step 4 a track lost inside the box a neighbour took rides with it,
and the pair share the boxes when it parts (:mod:`.policies.merged`, part of re-find).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from perception.tracking.association import Matches, Predictions, associate
from perception.tracking.config import TrackerConfig
from perception.tracking.kalman import BoxKalman
from perception.tracking.motion import FollowHypothesis, HomographyTransformation, from_homography
from perception.tracking.policies.births import BirthPolicy
from perception.tracking.policies.heirs import HeirMatcher
from perception.tracking.policies.memory import MemoryPolicy
from perception.tracking.policies.merged import MergedPolicy
from perception.tracking.policies.own_box import give_back
from perception.tracking.policies.reentry import ReentryPolicy
from perception.tracking.policies.refind import RefindPolicy
from perception.tracking.state import TrackRecord, means_to_xyxy, valid_boxes, xyxy_to_cxcywh
from perception.types import UNKNOWN_LABEL, Detection, Homography, Track, TrackState

# Enum members as module constants: a class attribute lookup on the enum costs ~0.2 us, and the
# steps test every track's state several times a frame.
_TENTATIVE, _CONFIRMED, _LOST = TrackState.TENTATIVE, TrackState.CONFIRMED, TrackState.LOST


@dataclass
class _Frame:
    """This frame's detections, split by score."""

    boxes: np.ndarray  # (D, 4) xyxy
    scores: np.ndarray  # (D,)
    embs: list[np.ndarray | None]  # appearance of each detection
    looks: list[np.ndarray | None]  # what each adds to its track's appearance memory
    high: list[int]
    low: list[int]
    image_size: tuple[int, int] | None
    motion: HomographyTransformation | None
    jump: bool  # the view jumped (a gimbal step)
    settling: bool  # new tracks wait to be confirmed while the view settles after a jump


class ByteTracker:
    """Two-stage (BYTE) tracker over detections of one camera.

    Track objects returned by :meth:`update` are fresh each frame (so results already handed to
    sinks never change), but the classifier's fields (label, label_confidence, class_scores,
    class_locked) set on the previous frame's object are carried over to the next one.
    """

    def __init__(self, cfg: TrackerConfig | None = None) -> None:
        self.cfg = cfg or TrackerConfig()
        k = self.cfg.kalman
        self.kf = BoxKalman(k.std_weight_position, k.std_weight_velocity, k.nominal_fps, k.min_noise_size_px)
        self.memory = MemoryPolicy(self.cfg.memory)
        self.refind = RefindPolicy(self.cfg.refind, self.cfg.max_lost_s)
        self.merged = MergedPolicy(self.cfg.refind.merged, self.cfg.high_thresh)
        self.reentry = ReentryPolicy(self.cfg.reentry, self.cfg.motion)
        self.heirs = HeirMatcher(self.reentry, self.refind)
        self.births = BirthPolicy(self.cfg.births, self.cfg.new_track_thresh)
        self.follow = FollowHypothesis(self.cfg.motion.follow_hypothesis, self.cfg.motion.follow_min_px)
        self.reset()

    def reset(self) -> None:
        """Drop every track; IDs keep counting up so they stay unique within a run."""
        self._tracks: list[TrackRecord] = []
        # Kalman states of self._tracks, row-aligned, so every filter step is one batched op.
        self._means = np.zeros((0, 8))
        self._covs = np.zeros((0, 8, 8))
        self._last_t: float | None = None
        self._clock = 0.0  # monotonic even when timestamps jump or repeat
        self._jump_clock = -np.inf  # tracker clock of the last jump of the view
        self.follow.reset()
        self.births.reset()
        self._next_id = getattr(self, "_next_id", 1)
        self.frame_count = 0

    @property
    def num_tracks(self) -> int:
        """Alive tracks (tentative, confirmed and lost)."""
        return len(self._tracks)

    def active_boxes(self, include_lost: bool = False) -> np.ndarray:
        """(N, 4) xyxy boxes of alive tracks in the last processed frame (e.g. flow exclusion)."""
        if not (keep := [include_lost or t.state is not _LOST for t in self._tracks]):
            return np.zeros((0, 4))
        return np.ascontiguousarray(means_to_xyxy(self._means[np.array(keep, dtype=bool)]))

    def update(
        self,
        dets: Sequence[Detection],
        H: Homography | None,  # noqa: N803
        timestamp: float,
        image_size: tuple[int, int] | None = None,
    ) -> list[Track]:
        """Advance all tracks to ``timestamp`` and associate this frame's detections.

        Args:
            dets: detections of the current frame (pixels of the current frame).
            H: homography from the previous frame to this one (None or identity: static camera).
            timestamp: frame time in seconds (velocities are px/s).
            image_size: (width, height) of the frame; enables re-find and re-entry.

        Returns:
            Confirmed tracks updated this frame, plus tentative / lost ones when configured.
        """
        dt = self._advance_clock(timestamp)
        frame = self._split(dets, from_homography(H, image_size, self.cfg.motion.identity_px), image_size)
        raw = self._predict(dt, frame)  # 1
        preds, refuted = self._warp(frame, raw, dt)  # 2
        matched, unmatched, left_high = self._associate_high(preds, frame)  # 3
        matched += self._associate_low(preds, frame, unmatched, matched)  # 4
        rows = (self._tracks, self._means, self._covs, preds.world)
        matched, left_high = self.merged.part(rows, matched, left_high, frame, self._clock)  # 4, parting
        tentative, left_high, unmatched_tentative = self._associate_tentative(preds, frame, left_high)  # 5
        matched += tentative
        self._update_matched(preds, frame, raw, matched)  # 6
        self.merged.follow(self._tracks, self._means, self._clock)
        dead = self._handle_unmatched(matched, unmatched_tentative) | refuted
        self._births_and_deaths(preds, frame, left_high, dead, dt)  # 7
        return self._outputs()

    # -- steps ------------------------------------------------------------------------------------

    def _advance_clock(self, timestamp: float) -> float:
        dt = 1.0 / self.cfg.kalman.nominal_fps
        if self._last_t is not None and 0.0 < timestamp - self._last_t < 10.0:
            dt = timestamp - self._last_t
        self._last_t = timestamp
        self._clock += dt
        self.frame_count += 1
        return dt

    def _split(
        self, dets: Sequence[Detection], motion: HomographyTransformation | None, image_size
    ) -> _Frame:
        cfg = self.cfg
        if dets:
            boxes = np.array([d.box for d in dets], dtype=float).reshape(-1, 4)
            scores = np.array([float(d.score) for d in dets])
        else:
            boxes, scores = np.zeros((0, 4)), np.zeros(0)
        ok = valid_boxes(boxes)
        if jump := self.reentry.is_jump(motion, image_size):
            self._jump_clock = self._clock
        self.heirs.note_view(settling := self._clock - self._jump_clock < cfg.motion.jump_settle_s)
        high, low = scores >= cfg.high_thresh, (scores >= cfg.low_thresh) & (scores < cfg.high_thresh)
        if ok is not None:
            high, low = high & ok, low & ok
        return _Frame(
            boxes=boxes,
            scores=scores,
            embs=[d.embedding for d in dets],
            looks=self.memory.looks(list(dets), boxes, image_size),
            high=high.nonzero()[0].tolist(),
            low=low.nonzero()[0].tolist(),
            image_size=image_size,
            motion=motion,
            jump=jump,
            settling=settling,
        )

    def _predict(self, dt: float, frame: _Frame) -> tuple[np.ndarray, np.ndarray] | None:
        """Step 1: every state to this frame's time; returns the unwarped prediction when the camera
        hypothesis needs it."""
        if not self._tracks:
            return None
        self._means, self._covs = self.kf.predict(self._means, self._covs, dt)
        for t in self._tracks:
            t.age += 1
        if frame.motion is None or frame.jump or not self.cfg.motion.camera_hypothesis:
            return None
        return self._means, self._covs

    def _warp(self, frame: _Frame, raw, dt: float) -> tuple[Predictions, set[int]]:
        """Step 2: the states into the current image; the policies' cues follow. Returns this frame's
        predictions and the waiting tracks the carried cues refute."""
        motion = frame.motion
        self.follow.observe(self._means[:, :2], motion, frame.jump)
        if self._tracks and motion is not None:
            if frame.jump:
                self.reentry.leave_view_in_jump(
                    self._tracks, self._means, motion, frame.image_size, self._clock
                )
            self._means, self._covs = motion.warp_states(self._means, self._covs)
        preds = Predictions(means_to_xyxy(self._means), means_to_xyxy(raw[0]) if raw is not None else None)
        if raw is None:  # the camera hypothesis, when on, already holds the second box
            preds.camera = self.follow.boxes(preds.world, self._tracks, dt)
        if not self._tracks:
            return preds, set()
        self.memory.prepare(preds, self._tracks, self._means, motion)
        self.reentry.edge_hypotheses(preds, self._tracks, self._clock, frame.image_size)
        self.reentry.carry(self._tracks, motion, frame.image_size)
        return preds, self.reentry.refute(self._tracks, frame.image_size, self._clock)

    def _waits_for_heir(self, t: TrackRecord) -> bool:
        """A lost track out of the ordinary association, waiting only for an heir."""
        return (
            self.refind.waiting(t, self._clock)
            or self.reentry.parked(t, self._clock)
            or self.reentry.behind(t)
        )

    def _stage(self, preds: Predictions, idx: list[int], frame: _Frame, det_idx, thresh: float):
        c, tracks = self.cfg.cost, self._tracks
        args = (thresh, c.distance_min_px, c.new_track_distance_scale, c.lost_penalty)
        return associate(preds, tracks, idx, frame.boxes, det_idx, *args)

    def _associate_high(self, preds: Predictions, frame: _Frame) -> tuple[Matches, list[int], list[int]]:
        """Step 3: confirmed and lost tracks vs the high detections."""
        pool = [i for i, t in enumerate(self._tracks) if t.state is _CONFIRMED]
        pool += [
            i
            for i, t in enumerate(self._tracks)
            if t.state is _LOST and not t.claimed and t.merge is None and not self._waits_for_heir(t)
        ]
        matched, unmatched, left = self._stage(preds, pool, frame, frame.high, self.cfg.match_thresh)
        c = self.cfg.cost
        if c.own_box_ratio > 0:  # a track whose own box scores low gives a look-alike's box back
            args = (frame.boxes, frame.low, c.own_box_ratio, self.cfg.low_match_thresh, c.distance_min_px)
            matched, back_t, back_d = give_back(preds, self._tracks, matched, *args)
            unmatched, left = sorted(unmatched + back_t), sorted(left + back_d)
        return matched, unmatched, left

    def _associate_low(self, preds: Predictions, frame: _Frame, unmatched: list[int], high: Matches):
        """Step 4: the confirmed tracks still unmatched vs the low detections; those left are lost
        (inside the box a neighbour took, when the merged-box policy finds them there)."""
        pool = [i for i in unmatched if self._tracks[i].state is _CONFIRMED]
        matched, still_unmatched, frame.low = self._stage(
            preds, pool, frame, frame.low, self.cfg.low_match_thresh
        )
        for i in still_unmatched:
            self._mark_lost(i, preds.world[i], frame.image_size)
        if still_unmatched and self.merged.enabled:
            args = (preds.world, high + matched, still_unmatched, frame.boxes, self._clock)
            self.merged.note(self._tracks, self._means, *args)
        return matched

    def _associate_tentative(
        self, preds: Predictions, frame: _Frame, left_high: list[int]
    ) -> tuple[Matches, list[int], list[int]]:
        """Step 5: tentative tracks vs the high detections nobody took. While the view settles after
        a jump, their detections are matched against the waiting tracks again (a first box smeared by
        a sliding view is a poor guide to which track came back)."""
        tracks = self._tracks
        pool = [i for i, t in enumerate(tracks) if t.state is _TENTATIVE]
        matched, unmatched, left_high = self._stage(
            preds, pool, frame, left_high, self.cfg.tentative_match_thresh
        )
        if self.cfg.reentry.retry_while_settling and frame.settling:
            self.heirs.retry(tracks, preds, frame.boxes, frame.embs, matched, frame.image_size, self._clock)
        return matched, left_high, unmatched

    def _update_matched(self, preds: Predictions, frame: _Frame, raw, matched: Matches) -> None:
        """Step 6: the Kalman update of every matched track in one batch, from the prior it was
        matched on, and the hand-over of IDs to confirmed heirs."""
        tracks = self._tracks
        if raw is not None and preds.used_camera:
            ri = sorted(preds.used_camera)
            self._means[ri], self._covs[ri] = raw[0][ri], raw[1][ri]
        elif preds.used_camera:
            self.follow.move_matched(self._means, sorted(preds.used_camera))
        for i in preds.used_still:  # it stood still: restart it there, at rest
            self._means[i, :4], self._means[i, 4:] = xyxy_to_cxcywh(preds.still[i])[0], 0.0
            tracks[i].at_rest = True
        if not matched:
            return
        ti = [m[0] for m in matched]
        di = [m[1] for m in matched]
        det_boxes = frame.boxes[di]
        z = xyxy_to_cxcywh(det_boxes)
        if ti == list(range(len(tracks))):  # every track, in order: no gather and scatter
            self._means, self._covs = self.kf.update(self._means, self._covs, z)
        else:
            self._means[ti], self._covs[ti] = self.kf.update(self._means[ti], self._covs[ti], z)
        confirm, may_confirm = self.cfg.min_hits, not frame.settling
        scores, clock, motion, jump = frame.scores[di].tolist(), self._clock, frame.motion, frame.jump
        note_step = self.reentry.note_step
        zs = z.tolist()
        hit = [tracks[i] for i in ti]
        # Row views of one fresh array stand in for a copy of each detection's box.
        for t, (cx, cy, _, _), box, score in zip(hit, zs, det_boxes, scores, strict=True):
            if t.last_det is None:
                t.motion.steps.clear()
            elif not jump:  # matched last frame too: one step
                note_step(t, cx, cy, motion, clock)
                t.at_rest = False
            t.hit(box, score, clock, copy=False)
            m = t.motion
            m.last_seen = (cx, cy)
            m.img_track.append((clock, cx, cy))
            state = t.state
            if state is _LOST or (state is _TENTATIVE and may_confirm and t.hits >= confirm):
                t.state = _CONFIRMED
        self.memory.on_matches(hit, zs, [frame.looks[d] for d in di])

    def _handle_unmatched(self, matched: Matches, unmatched_tentative: list[int]) -> set[int]:
        """Confirmed heirs take over the ID they claimed; the rest age. Returns the indices that die:
        the waiting tracks heirs took over, tentative tracks that missed (a false claim frees its
        waiting track) and lost tracks past their buffers."""
        tracks = self._tracks
        matched_set = {m[0] for m in matched}
        dead: set[int] = set()
        for i in matched_set:
            heir = tracks[i]
            if heir.state is _CONFIRMED and heir.heir_of is not None:
                gone = heir.heir_of
                heir.track_id, heir.last_output, heir.heir_of = gone.track_id, gone.last_output, None
                dead |= {j for j, t in enumerate(tracks) if t is gone}
        for i in unmatched_tentative:
            dead.add(i)
            if tracks[i].heir_of is not None:
                tracks[i].heir_of.claimed = False
        # One pass (after the claims freed above): the unmatched age, and lost tracks expire.
        for i, t in enumerate(tracks):
            if i in matched_set:
                continue
            t.time_since_update += 1
            t.last_det = None
            if t.state is _LOST and not t.claimed and self._lost_too_long(t):
                window = self.refind.cfg.max_s if t.exit.in_view else self.reentry.window()
                if t.exit.point is None or self._clock - t.exit.time > window:
                    dead.add(i)
        return dead

    def _births_and_deaths(
        self, preds: Predictions, frame: _Frame, left_high: list[int], dead: set[int], dt: float
    ) -> None:
        """Step 7: drop the dead and start the births policy's tracks from the detections nobody took
        (a newcomer near a waiting track claims it, or takes its ID at once when born confirmed)."""
        births = self.births.select(frame, left_high, dt, self.active_boxes)
        heirs = self.heirs.match(
            self._tracks, preds, frame.boxes, frame.embs, births.new, frame.image_size, dead, self._clock
        )
        born, taken_over = [], set()
        for d in births.new:
            gone, state = heirs.get(d), _CONFIRMED if d in births.confirmed else _TENTATIVE
            if gone is not None and state is _CONFIRMED:  # no tentative phase: take over now
                rec = TrackRecord(gone.track_id, state, float(frame.scores[d]), last_output=gone.last_output)
                taken_over.add(id(gone))
            else:
                rec = TrackRecord(self._next_id, state, float(frame.scores[d]), heir_of=gone)
                self._next_id += 1
            rec.last_det, rec.last_update_time = frame.boxes[d].copy(), self._clock
            rec.at_rest = d not in births.velocity  # else its velocity is the chain's, not the prior
            if frame.looks[d] is not None:
                rec.memory.add_appearance(frame.looks[d])
            born.append(rec)
        if dead or taken_over:
            self._keep([i for i, t in enumerate(self._tracks) if i not in dead and id(t) not in taken_over])
        if born:
            means, covs = self.births.initiate(self.kf, frame.boxes, births)
            self._tracks += born
            self._means = np.concatenate([self._means, means])
            self._covs = np.concatenate([self._covs, covs])

    # -- life cycle -------------------------------------------------------------------------------

    def _keep(self, rows: list[int]) -> None:
        self._tracks = [self._tracks[i] for i in rows]
        self._means, self._covs = self._means[rows], self._covs[rows]

    def _lost_too_long(self, t: TrackRecord) -> bool:
        """Unmatched for longer than the lost buffer (the margin absorbs the clock's rounding)."""
        return t.lost_for(self._clock) > self.cfg.max_lost_s + 1e-6

    def _mark_lost(self, i: int, box: np.ndarray, image_size: tuple[int, int] | None) -> None:
        """Turn confirmed track ``i`` LOST and let the policies note where it may come back."""
        t = self._tracks[i]
        t.state = _LOST
        t.exit.clear()
        t.exit.time = self._clock
        # Nothing measures a lost track's size: coasting on its size velocity shrinks or swells the
        # prediction frame by frame (ByteTrack zeroes the height velocity of lost tracks too).
        self._means[i, 6:8] = 0.0
        at_border = self.reentry.border_exit(box, image_size)
        t.exit.in_view = image_size is not None and at_border is None
        if at_border is not None and self.reentry.enabled:
            self.reentry.on_exit(t, i, self._means, box, at_border, image_size)
        elif t.exit.in_view:
            self.refind.on_lost(t)

    def _outputs(self) -> list[Track]:
        cfg = self.cfg.output
        tentative, lost, filtered = cfg.tentative, cfg.lost, cfg.box == "filtered"
        out: list[Track] = []
        boxes = None  # Kalman boxes: for tracks without this frame's detection, or all when filtered
        vel = self._means[:, 4:6].tolist()
        for i, t in enumerate(self._tracks):
            # A confirmed track that missed this frame has already turned LOST.
            state = t.state
            if (state is _TENTATIVE and not tentative) or (
                state is _LOST and (not lost or self._waits_for_heir(t))
            ):
                continue
            box = None if filtered else t.last_det
            if box is None:
                if boxes is None:  # rows of a row-major array: an output box is a plain (4,) array
                    boxes = np.ascontiguousarray(means_to_xyxy(self._means))
                box = boxes[i]
            prev = t.last_output
            # Positional, in Track's field order: keyword construction costs more per track.
            if prev is None:
                label, confidence, class_scores, locked = UNKNOWN_LABEL, 0.0, {}, False
            else:
                label, confidence, locked = prev.label, prev.label_confidence, prev.class_locked
                class_scores = dict(prev.class_scores)
            v = vel[i]
            tr = Track(
                t.track_id,
                box,
                t.score,
                state,
                label,
                confidence,
                class_scores,
                locked,
                t.age,
                t.hits,
                t.time_since_update,
                (v[0], v[1]),
            )
            t.last_output = tr
            out.append(tr)
        return out
