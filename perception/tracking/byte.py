"""BYTE multi-object tracker with ego-motion compensation of the Kalman states.

Association follows ByteTrack (Zhang et al., 2022): high-score detections are matched first to
confirmed and lost tracks (optionally the confirmed ones first and the lost ones to what is left,
DeepSORT's matching cascade), low-score detections then to the confirmed tracks still unmatched,
tentative tracks only to the leftover high detections, and new tracks start only from unmatched
high detections. Before association every track's Kalman mean and covariance is moved into the
current image through the frame homography (its Jacobian at the box centre), so a camera pan
does not look like target motion.

Targets that leave the view (a panning camera, a target crossing it) are kept longer than other
lost tracks (``reentry_max_s``): a new track born near where one left, in the image (a camera
that follows its target sees it come back at the same edge) or where the homography has carried the
exit point (a camera that swept away and back), inherits the old ID when it is confirmed; a false
birth that dies tentative leaves the old track waiting. Such a claim born in a box the border cuts
takes low-score detections too (``heir_low_match``): a target coming back in part scores low.
Past ``reentry_max_s`` only such an heir can take the ID, up to ``reentry_wait_s``; the exit point is
carried as a homogeneous point, so it stays right through a full turn and is known to be behind the
camera when it is.

Which of those cues a track waits at depends on how it left. One that held still in the world while
the camera turned away (its image motion was the homography's) comes back only where its exit point
is carried (``exit_world_frac``): the edge where it left is where the sweep brings the next target
in. The camera-fixed exit point stops being a cue after ``exit_camera_max_s`` (a camera that follows
its target catches up within seconds), and a waiting track whose carried point has been in view for
``exit_refute_s`` without it being seen there is dropped, or, still within ``reentry_max_s``, waits
at the edge it left by again: it flew on (``exit_edge_on_refute``). Without compensation the carried
point is the exit point, and none of this changes anything.

A track lost inside the view for longer than ``max_lost_s`` (a target the detector keeps missing)
waits the same way for ``refind_max_s``, with a tighter gate round where it was last seen (or where
its image velocity carries it: a target the camera follows), but no longer takes part in the ordinary
association: its coasting prediction has gone stale.

That warp assumes the target holds still in the world. A camera that follows its target (a gimbal
or a pilot keeping it centred) breaks the assumption: the target stays put in the image while the
warp moves its prediction by the camera's turn. With ``motion_hypotheses: warped+raw`` each track is
also predicted without the warp, a detection is matched on the cheaper of the two predictions, and
the matched track is updated from that prior (two motion models, world-fixed and camera-fixed).

Two guards against merged and tumbling targets. Size memory prices a detection against the predicted
box and against that box at the track's median recent size, and takes the worse: a few merged
detections (two drones seen as one box) drag the Kalman size until it fits anything, the median
stays. A lost track is also sought where it was last seen (``lost_hypotheses: coast+still``; the point
follows the homography), at a small penalty: a target that stopped while missed (a crash, a hover) is
not where its stale velocity says.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from perception.tracking.config import TrackerConfig
from perception.tracking.costs import association_cost, linear_assignment
from perception.tracking.kalman import BoxKalman
from perception.tracking.reentry import ExitPoint, clipped_by_border, exit_point, match_reentries
from perception.types import Detection, Homography, Track, TrackState

_SIZE_HISTORY = 15  # matched detection sizes kept per track (re-find and size memory)
_COV_CAP = 1e8  # px^2: largest Kalman covariance entry kept (a 10^4 px sigma)
_MIN_SIZE_SAMPLES = 3  # fewer than this: the Kalman size stands in for the remembered one
_APPEARANCE_RATE = 0.2  # weight of the newest detection in a track's running appearance
_MIN_APPEARANCE_SAMPLES = 5  # fewer than this: a track's appearance spread is not known
_EXIT_MOTION_S = 1.0  # s of consecutive hits that say how a track leaving the view moved
_MIN_EXIT_STEP_PX = 0.5  # px a frame: slower image motion at exit says nothing about who moved it


@dataclass
class _TrackRecord:
    """Internal state of one track (the public view is :class:`perception.types.Track`)."""

    track_id: int
    state: TrackState
    score: float
    hits: int = 1
    age: int = 0
    time_since_update: int = 0
    last_update_time: float = 0.0  # tracker clock (s) of the last matched (or first) detection
    last_output: Track | None = None
    # Re-entry bookkeeping: where the track left the view (cx, cy clipped to the frame, w, h), whether
    # a tentative heir has claimed it, and for a heir the exited record whose ID it will take.
    exit_point: ExitPoint | None = None
    exit_time: float = 0.0  # tracker clock (s) when it left
    claimed: bool = False
    heir_of: _TrackRecord | None = None
    last_det: np.ndarray | None = None  # the detection box matched this frame (None when missed)
    # Widths and heights of the last matched detections (re-find's exit size, size memory).
    recent_w: deque[float] = field(default_factory=lambda: deque(maxlen=_SIZE_HISTORY))
    recent_h: deque[float] = field(default_factory=lambda: deque(maxlen=_SIZE_HISTORY))
    # Their median, refreshed on each match; NaN while there are fewer than _MIN_SIZE_SAMPLES.
    memory_wh: tuple[float, float] = (float("nan"), float("nan"))
    lost_in_view: bool = False  # lost away from the border (its exit point is where it was last seen)
    # Where an exited track left, as a homogeneous image point carried by every frame's homography and
    # never divided through: it stays exact however far the camera turns (a point behind the camera
    # has w < 0: no world position in the image until the camera turns back).
    exit_ray: np.ndarray | None = None
    # Image positions (tracker clock, cx, cy) of the last matched detections, never warped: once the
    # track is lost, its camera-fixed coast (where a target the camera follows goes on moving in the
    # image) extrapolates them (``_camera_coast``).
    img_track: deque[tuple[float, float, float]] = field(default_factory=lambda: deque(maxlen=6))
    last_seen: tuple[float, float] | None = None  # last matched detection's centre, in the current image
    # Frame-to-frame steps (tracker clock, image dx, dy, world dx, dy) of its last consecutive hits: the
    # image step less the homography's motion at the point is its motion against the world
    # (exit_world_frac).
    steps: deque[tuple[float, float, float, float, float]] = field(default_factory=lambda: deque(maxlen=60))
    # Tracker clock since when a parked track's carried exit point (or, within its re-entry window,
    # a still-seeming one's) has been inside the view (None: outside); past exit_refute_s the track is
    # dropped (or waits at its held-back edge).
    ray_in_view_since: float | None = None
    # A track that left holding still in the world waits only where the homographies carry it; the
    # edge where it left is held back here (camera-fixed), to be its cue again should the carried point
    # come into view without it (it flew on: ``exit_refute_s``), and the carried point then no more.
    held_edge: tuple[float, float] | None = None
    ray_refuted: bool = False
    # Running mean of its matched detections' appearance (``Detection.embedding``), None until one,
    # the running variance about it per channel and how many detections went into them.
    appearance: np.ndarray | None = None
    appearance_var: np.ndarray | None = None
    appearance_n: int = 0

    def add_appearance(self, emb: np.ndarray) -> None:
        """Fold one matched detection's appearance into the running mean and variance."""
        emb = np.asarray(emb, dtype=float)
        if self.appearance is None:
            self.appearance, self.appearance_var = emb.copy(), np.zeros_like(emb)
        else:
            diff = emb - self.appearance
            self.appearance = self.appearance + _APPEARANCE_RATE * diff
            self.appearance_var = (1 - _APPEARANCE_RATE) * (self.appearance_var + _APPEARANCE_RATE * diff**2)
        self.appearance_n += 1

    def appearance_spread(self) -> float:
        """Norm of the per-channel standard deviation of its appearance, NaN until enough samples."""
        if self.appearance_var is None or self.appearance_n < _MIN_APPEARANCE_SAMPLES:
            return float("nan")
        return float(np.sqrt(self.appearance_var.sum()))


@dataclass
class _Predictions:
    """This frame's predicted boxes of every track: warped by the homography (world-fixed) and, when
    kept, unwarped (camera-fixed); ``used_camera`` collects the tracks matched on the latter."""

    world: np.ndarray
    camera: np.ndarray | None = None
    used_camera: set[int] = field(default_factory=set)
    memory_wh: np.ndarray | None = None  # (N, 2) median recent size per track, NaN where too few
    still: dict[int, np.ndarray] = field(default_factory=dict)  # lost track -> box where last seen
    used_still: set[int] = field(default_factory=set)


def _median(values: deque[float]) -> float:
    """Median of a short history (plain Python: np.median costs ~15 us per call, this ~1 us)."""
    v = sorted(values)
    n = len(v)
    return v[n // 2] if n % 2 else (v[n // 2 - 1] + v[n // 2]) / 2


def _cut_by_border(boxes: np.ndarray, image_size: tuple[int, int] | None, margin: float) -> np.ndarray:
    """(N,) whether each xyxy box lies within ``margin`` px of the frame's border (all False when
    ``margin`` is 0 or the frame size is unknown)."""
    if margin <= 0 or image_size is None:
        return np.zeros(len(boxes), dtype=bool)
    return clipped_by_border(boxes, image_size, margin).any(axis=1)


def _unit_ray(cx: float, cy: float) -> np.ndarray:
    """Image point (cx, cy) as a unit-length homogeneous vector (an exit ray)."""
    return np.array([cx, cy, 1.0]) / float(np.hypot(np.hypot(cx, cy), 1.0))


def _xyxy_to_cxcywh(b: np.ndarray) -> np.ndarray:
    b = np.asarray(b, dtype=float).reshape(-1, 4)
    cx, cy = (b[:, 0] + b[:, 2]) / 2, (b[:, 1] + b[:, 3]) / 2
    return np.stack([cx, cy, b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]], 1)


def _means_to_xyxy(means: np.ndarray) -> np.ndarray:
    if len(means) == 0:
        return np.zeros((0, 4))
    cx, cy = means[:, 0], means[:, 1]
    w, h = np.maximum(means[:, 2], 1.0), np.maximum(means[:, 3], 1.0)
    return np.stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2], axis=1)


class ByteTracker:
    """Two-stage (BYTE) tracker over detections of one camera.

    Track objects returned by :meth:`update` are fresh each frame (so results already handed to
    sinks never change), but the classifier's fields (label, label_confidence, class_scores,
    class_locked) set on the previous frame's object are carried over to the next one.
    """

    def __init__(self, cfg: TrackerConfig | None = None) -> None:
        self.cfg = cfg or TrackerConfig()
        self.kf = BoxKalman(
            self.cfg.std_weight_position,
            self.cfg.std_weight_velocity,
            self.cfg.nominal_fps,
            self.cfg.min_noise_size_px,
        )
        self.reset()

    def reset(self) -> None:
        """Drop every track; IDs keep counting up so they stay unique within a run."""
        self._tracks: list[_TrackRecord] = []
        # Kalman states of self._tracks, row-aligned, so every filter step is one batched op.
        self._means = np.zeros((0, 8))
        self._covs = np.zeros((0, 8, 8))
        self._last_t: float | None = None
        self._clock = 0.0
        self._jump_clock = -math.inf  # tracker clock of the last jump of the view
        if not hasattr(self, "_next_id"):
            self._next_id = 1
        self.frame_count = 0

    @property
    def num_tracks(self) -> int:
        """Alive tracks (tentative, confirmed and lost)."""
        return len(self._tracks)

    def active_boxes(self, include_lost: bool = False) -> np.ndarray:
        """(N, 4) xyxy boxes of alive tracks in the last processed frame (e.g. flow exclusion)."""
        keep = [include_lost or t.state is not TrackState.LOST for t in self._tracks]
        return _means_to_xyxy(self._means[np.array(keep, dtype=bool)]) if keep else np.zeros((0, 4))

    def _dt(self, timestamp: float) -> float:
        nominal = 1.0 / self.cfg.nominal_fps
        if self._last_t is None:
            return nominal
        dt = timestamp - self._last_t
        return dt if 0.0 < dt < 10.0 else nominal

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
            image_size: (width, height) of the frame; enables re-entry of tracks that left the view.

        Returns:
            Confirmed tracks updated this frame, plus tentative / lost ones when configured.
        """
        cfg = self.cfg
        dt = self._dt(timestamp)
        self._last_t = timestamp
        self._clock += dt  # monotonic even when timestamps jump or repeat
        self.frame_count += 1
        tracks = self._tracks

        # 1) Predict and move every state into the current image.
        raw: tuple[np.ndarray, np.ndarray] | None = None  # camera-fixed prediction, when kept
        hm = None if H is None or H.matrix is None else np.asarray(H.matrix, dtype=float)
        if hm is not None and not np.all(np.isfinite(hm)):
            hm = None
        jump = self._is_view_jump(hm, image_size)
        if jump:
            self._jump_clock = self._clock
        # After a jump a servo's camera is still sliding to where it reported (jump_settle_s).
        settling = self._clock - self._jump_clock < cfg.jump_settle_s
        if tracks:
            means, covs = self.kf.predict(self._means, self._covs, dt)
            if hm is not None:
                if cfg.motion_hypotheses == "warped+raw" and not jump:
                    raw = (means, covs)
                if jump:
                    self._leave_view_in_jump(means, hm, image_size)
                means, covs = self.kf.warp(means, covs, hm)
                # An exit point turning towards 90 deg off the axis has a near-singular warp; through a
                # few seconds of turning its covariance would reach 1e75 and overflow. Scaled down (still
                # positive definite) to a sigma of 10^4 px, far beyond any gate.
                peak = np.abs(covs).max(axis=(1, 2))
                big = peak > _COV_CAP
                if big.any():
                    covs[big] *= (_COV_CAP / peak[big])[:, None, None]
            self._means, self._covs = means, covs
            for t in tracks:
                t.age += 1
        preds = _Predictions(_means_to_xyxy(self._means), _means_to_xyxy(raw[0]) if raw is not None else None)
        refuted: set[int] = set()
        if tracks:
            moved = hm if hm is not None and np.any(hm != np.eye(3)) else None  # None: points stay put
            self._prepare_memory(preds, moved)
            self._carry_exit_rays(moved)
            refuted = self._refute_exits(image_size)

        embs = [d.embedding for d in dets]
        # 2) Split detections by score.
        if dets:
            boxes = np.array([d.box for d in dets], dtype=float).reshape(-1, 4)
            scores = np.array([float(d.score) for d in dets])
        else:
            boxes, scores = np.zeros((0, 4)), np.zeros(0)
        ok = np.all(np.isfinite(boxes), axis=1) & (boxes[:, 2] > boxes[:, 0]) & (boxes[:, 3] > boxes[:, 1])
        # The look a matched or new track takes in from each detection: none from a box the frame cuts.
        cut = _cut_by_border(boxes, image_size, cfg.appearance_border_px).tolist()
        looks = [None if c else e for e, c in zip(embs, cut, strict=True)]
        high = np.flatnonzero(ok & (scores >= cfg.high_thresh))
        low = np.flatnonzero(ok & (scores >= cfg.low_thresh) & (scores < cfg.high_thresh))

        matched: list[tuple[int, int]] = []  # (track index, detection index)
        idx_conf = [i for i, t in enumerate(tracks) if t.state is TrackState.CONFIRMED]
        idx_lost = [
            i
            for i, t in enumerate(tracks)
            if t.state is TrackState.LOST
            and not t.claimed
            and not (self._awaits_refind(t) or self._parked(t) or self._behind(t))
        ]
        idx_tent = [i for i, t in enumerate(tracks) if t.state is TrackState.TENTATIVE]

        # 3) First association: confirmed + lost tracks vs high detections (ByteTrack), or the confirmed
        #    ones first and the lost ones on what is left (the matching cascade of DeepSORT).
        if cfg.lost_tracks == "after_confirmed":
            m1, um_t, um_d = self._associate(preds, idx_conf, boxes, high, cfg.match_thresh)
            m1b, um_lost, um_d = self._associate(preds, idx_lost, boxes, um_d, cfg.match_thresh)
            m1, um_t = m1 + m1b, um_t + um_lost
        else:
            m1, um_t, um_d = self._associate(preds, idx_conf + idx_lost, boxes, high, cfg.match_thresh)
        matched += m1
        remaining_high = um_d

        # 4) Second association: still-unmatched confirmed tracks vs low detections.
        pool2 = [i for i in um_t if tracks[i].state is TrackState.CONFIRMED]
        m2, um_t2, low_left = self._associate(preds, pool2, boxes, low, cfg.low_match_thresh)
        matched += m2
        for i in um_t2:
            self._mark_lost(tracks[i], i, preds.world[i], image_size)

        # 5) Tentative tracks vs the high detections nobody took.
        m3, um_tent, remaining_high = self._associate(
            preds, idx_tent, boxes, remaining_high, cfg.tentative_match_thresh
        )
        matched += m3
        if cfg.heir_low_match:
            # A target coming back over the edge is often seen at low scores while the border still
            # cuts it; its claim on the track that left there is the prior that makes such a
            # detection its own. (Claims born inside the view get no such help: clutter the camera
            # sweeps across the gate claims too.)
            claims = [
                i
                for i in um_tent
                if tracks[i].heir_of is not None
                and tracks[i].last_det is not None
                and _cut_by_border(tracks[i].last_det[None], image_size, cfg.appearance_border_px)[0]
            ]
            m3b, _, _ = self._associate(preds, claims, boxes, low_left, cfg.tentative_match_thresh)
            matched += m3b
            m3 = m3 + m3b
            taken = {i for i, _ in m3b}
            um_tent = [i for i in um_tent if i not in taken]
        if cfg.reentry_match == "each_hit" or (cfg.reentry_match == "settling" and settling):
            self._retry_reentries(preds, boxes, embs, m3, image_size)
        elif cfg.reentry_match == "settling" and cfg.reentry_retry_cut and m3 and image_size is not None:
            # A first box the border cut is as poor a guide to which track came back as a smeared one:
            # such a newcomer is matched against the exited tracks again at its next hit.
            seen = [(i, d) for i, d in m3 if tracks[i].last_det is not None]  # last_det: the previous box
            prev = np.array([tracks[i].last_det for i, _ in seen]).reshape(-1, 4)
            cut = clipped_by_border(prev, image_size, cfg.appearance_border_px).any(axis=1).tolist()
            retry = [m for m, c in zip(seen, cut, strict=True) if c]
            self._retry_reentries(preds, boxes, embs, retry, image_size)  # nothing to do when empty

        # 6) Kalman update of every matched track in one batch, from the prior it was matched on.
        if raw is not None and preds.used_camera:
            ri = sorted(preds.used_camera)
            self._means[ri], self._covs[ri] = raw[0][ri], raw[1][ri]
        for i in preds.used_still:  # it stood still: restart it there, at rest
            self._means[i, :4], self._means[i, 4:] = _xyxy_to_cxcywh(preds.still[i])[0], 0.0
        if matched:
            ti = [m[0] for m in matched]
            di = [m[1] for m in matched]
            z = _xyxy_to_cxcywh(boxes[di])
            means, covs = self.kf.update(self._means[ti], self._covs[ti], z)
            self._means[ti], self._covs[ti] = means, covs
            for (i, d), (cx, cy, w, h) in zip(matched, z.tolist(), strict=True):
                t = tracks[i]
                if t.last_det is not None and not jump:  # matched last frame too: one step
                    self._note_step(t, cx, cy, hm)
                elif t.last_det is None:
                    t.steps.clear()
                t.score = float(scores[d])
                t.hits += 1
                t.time_since_update = 0
                t.last_update_time = self._clock
                t.exit_point = None
                t.last_det = boxes[d].copy()
                if looks[d] is not None:
                    t.add_appearance(looks[d])
                t.recent_w.append(w)
                t.recent_h.append(h)
                if len(t.recent_w) >= _MIN_SIZE_SAMPLES:
                    t.memory_wh = (_median(t.recent_w), _median(t.recent_h))
                t.last_seen = (cx, cy)
                t.img_track.append((self._clock, cx, cy))
                t.lost_in_view = False
                if t.state is TrackState.LOST or (
                    t.state is TrackState.TENTATIVE and t.hits >= cfg.min_hits and not settling
                ):
                    t.state = TrackState.CONFIRMED
        matched_set = {m[0] for m in matched}
        dead: set[int] = set()
        for i in matched_set:  # a confirmed heir takes over the ID of the track that left
            heir = tracks[i]
            if heir.state is TrackState.CONFIRMED and heir.heir_of is not None:
                gone = heir.heir_of
                heir.track_id, heir.last_output, heir.heir_of = gone.track_id, gone.last_output, None
                dead |= {j for j, t in enumerate(tracks) if t is gone}
        for i, t in enumerate(tracks):
            if i not in matched_set:
                t.time_since_update += 1
                t.last_det = None

        # 7) Life cycle: drop tentative misses and long-lost tracks; start new tracks.
        for i in um_tent:
            if tracks[i].time_since_update > cfg.tentative_max_misses:
                dead.add(i)
                if tracks[i].heir_of is not None:  # a false re-entry: the exited track waits on
                    tracks[i].heir_of.claimed = False
        dead |= {
            i
            for i, t in enumerate(tracks)
            if t.state is TrackState.LOST
            and not t.claimed
            and self._lost_too_long(t)
            and (t.exit_point is None or self._clock - t.exit_time > self._exit_window(t))
        }
        dead |= refuted
        new = [d for d in remaining_high if scores[d] >= cfg.new_track_thresh]
        heirs = self._reentries(preds, boxes, embs, new, image_size, dead)
        if dead:
            alive = [i for i in range(len(tracks)) if i not in dead]
            self._tracks = [tracks[i] for i in alive]
            self._means, self._covs = self._means[alive], self._covs[alive]
        if new:
            means, covs = self.kf.initiate(_xyxy_to_cxcywh(boxes[new]))
            state = TrackState.CONFIRMED if cfg.min_hits <= 1 else TrackState.TENTATIVE
            for d in new:
                gone = heirs.get(d)
                if gone is not None and state is TrackState.CONFIRMED:  # no tentative phase: take over now
                    rec = _TrackRecord(
                        gone.track_id,
                        state,
                        float(scores[d]),
                        last_output=gone.last_output,
                        last_det=boxes[d].copy(),
                        last_update_time=self._clock,
                    )
                    self._drop(gone)
                else:
                    rec = _TrackRecord(
                        self._next_id,
                        state,
                        float(scores[d]),
                        heir_of=gone,
                        last_det=boxes[d].copy(),
                        last_update_time=self._clock,
                    )
                    self._next_id += 1
                if looks[d] is not None:
                    rec.add_appearance(looks[d])
                self._tracks.append(rec)
            self._means = np.concatenate([self._means, means])
            self._covs = np.concatenate([self._covs, covs])

        return self._outputs()

    def _lost_too_long(self, t: _TrackRecord) -> bool:
        """Unmatched for longer than the lost buffer (the margin absorbs the clock's rounding)."""
        return self._clock - t.last_update_time > self.cfg.max_lost_s + 1e-6

    def _exit_window(self, t: _TrackRecord) -> float:
        """Seconds a lost track with an exit point is kept: re-find, or re-entry (the longer of the two
        re-entry windows)."""
        cfg = self.cfg
        return cfg.refind_max_s if t.lost_in_view else max(cfg.reentry_max_s, cfg.reentry_wait_s)

    def _parked(self, t: _TrackRecord) -> bool:
        """Out of view past reentry_max_s: it waits only for an heir (up to reentry_wait_s)."""
        return (
            t.exit_point is not None
            and not t.lost_in_view
            and self._clock - t.exit_time > self.cfg.reentry_max_s + 1e-6
        )

    @staticmethod
    def _behind(t: _TrackRecord) -> bool:
        """Its exit point has turned behind the camera: the warped Kalman state means nothing now."""
        return t.exit_ray is not None and t.exit_ray[2] <= 1e-9

    def _carry_exit_rays(self, hm: np.ndarray | None) -> None:
        """Move every exit point into the current image through ``hm`` (None: the camera held still),
        kept homogeneous at unit length."""
        if hm is None:
            return
        for t in self._tracks:
            if t.exit_ray is not None:
                r = hm @ t.exit_ray
                n = float(np.linalg.norm(r))
                t.exit_ray = r / n if n > 0 and np.isfinite(n) else None

    def _refute_exits(self, image_size: tuple[int, int] | None) -> set[int]:
        """Indices of the parked tracks whose carried exit point has been inside the view for
        ``exit_refute_s`` without it being seen there: it did not hold still, and its point would only
        hand its ID to whatever passes there later. A track still in its re-entry window that left
        holding still gets back the edge it left by as its cue instead (``exit_edge_on_refute``),
        after ``exit_edge_refute_s``.
        (Without compensation the point stays at the border, outside the margin, and nothing is
        refuted.)"""
        limit = self.cfg.exit_refute_s
        refuted: set[int] = set()
        if limit <= 0 or image_size is None:
            return refuted
        w, h = image_size
        margin = self.cfg.reentry_border_frac * min(w, h)
        for i, t in enumerate(self._tracks):
            if t.claimed or t.exit_ray is None or t.state is not TrackState.LOST:
                continue
            parked = self._parked(t)
            if not parked and (t.held_edge is None or t.ray_refuted):
                continue
            need = limit if parked else self.cfg.exit_edge_refute_s
            x, y, z = t.exit_ray
            if not (z > 1e-9 and margin < x / z < w - margin and margin < y / z < h - margin):
                t.ray_in_view_since = None
            elif t.ray_in_view_since is None:
                t.ray_in_view_since = self._clock
            elif self._clock - t.ray_in_view_since > need + 1e-6:
                if parked:
                    refuted.add(i)
                else:
                    # Still in its re-entry window (the filter above leaves only tracks with a held
                    # edge): it flew on, and may come back by the edge it left.
                    t.exit_point = (t.held_edge[0], t.held_edge[1], t.exit_point[2], t.exit_point[3])
                    t.held_edge, t.ray_refuted, t.ray_in_view_since = None, True, None
        return refuted

    def _is_view_jump(self, hm: np.ndarray | None, image_size: tuple[int, int] | None) -> bool:
        """Whether ``hm`` moves the image centre farther than ``view_jump_frac`` of the diagonal, or
        behind the camera (a gimbal step)."""
        frac = self.cfg.view_jump_frac
        if hm is None or image_size is None or frac <= 0:
            return False
        w, h = image_size
        c = hm @ np.array([w / 2, h / 2, 1.0])
        if c[2] <= 1e-9:
            return True
        return float(np.hypot(c[0] / c[2] - w / 2, c[1] / c[2] - h / 2)) > frac * float(np.hypot(w, h))

    def _leave_view_in_jump(self, means: np.ndarray, hm: np.ndarray, image_size: tuple[int, int]) -> None:
        """Before ``hm``, a jump of the view, is applied: forget camera-fixed memory, and turn every
        confirmed or lost track it carries out of the image into an exited one whose exit point is
        only its ray (``means`` are the predictions in the previous image; their velocities of the
        ones that leave are zeroed, as at any exit)."""
        w, h = image_size
        uvw = np.concatenate([means[:, :2], np.ones((len(means), 1))], axis=1) @ hm.T
        nan = float("nan")
        for i, t in enumerate(self._tracks):
            t.img_track.clear()  # the image motion before the jump says nothing after it
            t.steps.clear()
            if t.state is TrackState.TENTATIVE:
                continue
            x, y, z = uvw[i]
            if z > 1e-9 and 0.0 <= x / z <= w and 0.0 <= y / z <= h and t.exit_ray is None:
                # Still in view: the warped prediction carries it, and a lost one's re-find point
                # (where it was last seen) goes with the world as well.
                if t.exit_point is not None:
                    ex, ey, ez = hm @ np.array([t.exit_point[0], t.exit_point[1], 1.0])
                    ok = ez > 1e-9
                    t.exit_point = (ex / ez if ok else nan, ey / ez if ok else nan, *t.exit_point[2:])
                continue
            if t.exit_point is not None:
                # An exited (or lost) track's place in the old image is someone else's place now.
                t.exit_point = (nan, nan, t.exit_point[2], t.exit_point[3])
            t.held_edge = None  # so is the edge a still-seeming one left by
            if t.exit_ray is not None:
                continue  # already out of view: its ray goes on through the homographies
            bw, bh = t.memory_wh if not math.isnan(t.memory_wh[0]) else (means[i, 2], means[i, 3])
            if t.state is TrackState.CONFIRMED:
                t.state = TrackState.LOST
                t.exit_time = self._clock
            t.lost_in_view = False
            t.last_seen = None
            t.exit_point = (nan, nan, float(bw), float(bh))
            t.exit_ray = _unit_ray(means[i, 0], means[i, 1])  # carried through hm right after the warp
            means[i, 4:] = 0.0

    def _note_step(self, t: _TrackRecord, cx: float, cy: float, hm: np.ndarray | None) -> None:
        """Record a consecutive hit's step in the image and against the world (the homography's
        image of last frame's centre is where a world-fixed target would be now)."""
        px, py = (t.last_det[0] + t.last_det[2]) / 2, (t.last_det[1] + t.last_det[3]) / 2
        wx, wy = px, py
        if hm is not None:
            u, v, w = hm @ np.array([px, py, 1.0])
            if w <= 1e-9:
                t.steps.clear()
                return
            wx, wy = u / w, v / w
        t.steps.append((self._clock, cx - px, cy - py, cx - wx, cy - wy))

    def _left_with_world(self, t: _TrackRecord, image_size: tuple[int, int]) -> bool:
        """Whether a track leaving the view held still in the world while it was seen: over its last
        second of consecutive hits its image motion was mostly the camera's (``exit_world_frac``), and
        what was left is slow enough that holding still keeps it within the re-entry gate for the
        re-entry window (a target that flies on comes back anywhere, so it keeps both exit cues)."""
        frac = self.cfg.exit_world_frac
        if frac <= 0 or len(t.steps) < 2:
            return False
        end = t.steps[-1][0]
        recent = np.array([st for st in t.steps if st[0] >= end - _EXIT_MOTION_S])
        if len(recent) < 2:
            return False
        span = end - recent[0, 0] + (recent[1, 0] - recent[0, 0])  # the first step's own time too
        s = recent[:, 1:].sum(axis=0)
        image, world = float(np.hypot(s[0], s[1])), float(np.hypot(s[2], s[3]))
        drift = world / span * self.cfg.reentry_max_s  # px it would drift through the re-entry window
        gate = self.cfg.reentry_max_dist * float(np.hypot(*image_size))
        return image >= _MIN_EXIT_STEP_PX * len(recent) and world < frac * image and drift <= gate

    def _awaits_refind(self, t: _TrackRecord) -> bool:
        """Lost in view past max_lost_s: it waits only for an heir (re-find), neither matched nor
        output, since seconds of coasting on a stale velocity would sweep it across other targets."""
        return t.lost_in_view and self._lost_too_long(t)

    def _mark_lost(
        self, t: _TrackRecord, i: int, box: np.ndarray, image_size: tuple[int, int] | None
    ) -> None:
        """Turn a confirmed track LOST and note where it can be re-entered or re-found from."""
        cfg = self.cfg
        t.state = TrackState.LOST
        t.exit_time = self._clock
        # Nothing measures a lost track's size: coasting on its size velocity shrinks (or swells) the
        # prediction frame by frame, and a target hidden behind another comes back at the size it had.
        # ByteTrack zeroes the height velocity of tracks that are not tracked for the same reason.
        self._means[i, 6:8] = 0.0
        t.exit_point = None
        t.exit_ray = None
        t.ray_in_view_since = None
        t.held_edge, t.ray_refuted = None, False
        at_border = exit_point(box, image_size, cfg.reentry_border_frac) if image_size is not None else None
        t.lost_in_view = image_size is not None and at_border is None
        if at_border is not None and cfg.reentry_max_s > 0:
            if self._left_with_world(t, image_size):  # it comes back only where the homographies carry it
                if cfg.exit_edge_on_refute:
                    t.held_edge = (at_border[0], at_border[1])
                at_border = (float("nan"), float("nan"), at_border[2], at_border[3])
            if t.recent_w:
                # The Kalman size follows the boxes the frame clips as the target leaves, down to a
                # sliver (M7: 2x8 px for a 7x8 drone), which the re-entry size gate would then hold
                # against its full-size return; the size of its recent detections does not shrink so.
                w, h = max(at_border[2], _median(t.recent_w)), max(at_border[3], _median(t.recent_h))
                at_border = (at_border[0], at_border[1], w, h)
            t.exit_point = at_border
            cx, cy = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
            t.exit_ray = _unit_ray(cx, cy)
            # Out of view nothing corrects the velocity: hold the exit point still in the world
            # instead of extrapolating it for seconds.
            self._means[i, 4:] = 0.0
        elif t.lost_in_view and cfg.refind_max_s > 0 and t.last_det is not None:
            # Where it was last seen (a confirmed track was matched last frame, and last_det is only
            # cleared after this step), at its typical recent size: the last box of a fading target is
            # often a sliver of it, which would fail the size gate against its next full detection.
            cx, cy, w, h = _xyxy_to_cxcywh(t.last_det)[0]
            if t.recent_w:
                w, h = _median(t.recent_w), _median(t.recent_h)
            t.exit_point = (float(cx), float(cy), float(w), float(h))

    def _reentries(
        self,
        preds: _Predictions,
        boxes: np.ndarray,
        embs: list[np.ndarray | None],
        new: list[int],
        image_size: tuple[int, int] | None,
        dead: set[int],
    ) -> dict[int, _TrackRecord]:
        """This frame's new-track detections that come back as a track that left: {det index: record}
        (``embs``: the appearance of every detection of the frame, None where unknown)."""
        if not new or image_size is None:
            return {}
        cand = [
            i
            for i, t in enumerate(self._tracks)
            if t.state is TrackState.LOST and t.exit_point is not None and not t.claimed and i not in dead
        ]
        if not cand:
            return {}
        exits = np.array([self._tracks[i].exit_point for i in cand], dtype=float)
        cfg = self.cfg
        if cfg.exit_camera_max_s > 0:  # long gone: only where the homographies carry it
            for r, i in enumerate(cand):
                t = self._tracks[i]
                if not t.lost_in_view and self._clock - t.exit_time > cfg.exit_camera_max_s + 1e-6:
                    exits[r, :2] = np.nan
        gates = np.array(
            [cfg.refind_max_dist if self._tracks[i].lost_in_view else cfg.reentry_max_dist for i in cand]
        )
        world = _xyxy_to_cxcywh(preds.world[cand])
        # A track lost in view is also sought where its image motion carries it: a target the camera
        # follows keeps moving in the image, not in the world the homography describes. (For one that
        # left the view its exit point plays that part.)
        camera = np.full((len(cand), 2), np.nan)
        for r, i in enumerate(cand):
            t = self._tracks[i]
            if t.ray_refuted:
                world[r, :2] = np.nan
            elif t.exit_ray is not None:  # behind the camera (w <= 0): no world position in this image
                world[r, :2] = t.exit_ray[:2] / t.exit_ray[2] if t.exit_ray[2] > 1e-9 else np.nan
            if t.lost_in_view and t.img_track:
                camera[r] = self._camera_coast(t)
        appearance, spread = None, None
        if cfg.reentry_appearance_weight > 0:
            det_app = [embs[d] for d in new]
            trk_app = [self._tracks[i].appearance for i in cand]
            n_ch = next((len(a) for a in det_app + trk_app if a is not None), 0)
            if n_ch:
                da = np.array([a if a is not None else np.full(n_ch, np.nan) for a in det_app], dtype=float)
                ta = np.array([a if a is not None else np.full(n_ch, np.nan) for a in trk_app], dtype=float)
                appearance = (ta, da, cfg.reentry_appearance_weight)
                spread = np.array([self._tracks[i].appearance_spread() for i in cand])
        pairs = match_reentries(
            _xyxy_to_cxcywh(boxes[new]),
            world,
            exits,
            image_size,
            gates,
            ambiguity_ratio=cfg.reentry_ambiguity_ratio,
            ambiguity_ages=(
                np.array([self._clock - self._tracks[i].exit_time for i in cand])
                if cfg.reentry_ambiguity_age_ratio > 0
                else None
            ),
            ambiguity_age_ratio=cfg.reentry_ambiguity_age_ratio,
            camera_xy=camera,
            appearance=appearance,
            appearance_spread=spread if cfg.reentry_appearance_separation > 0 else None,
            appearance_separation=cfg.reentry_appearance_separation,
            size_weight=cfg.reentry_size_weight,
            det_clipped=(
                clipped_by_border(boxes[new], image_size, cfg.appearance_border_px)
                if cfg.reentry_clipped_size
                else None
            ),
        )
        out = {}
        for r, c in pairs:
            rec = self._tracks[cand[r]]
            rec.claimed = True
            out[new[c]] = rec
        return out

    def _retry_reentries(
        self,
        preds: _Predictions,
        boxes: np.ndarray,
        embs: list[np.ndarray | None],
        matched: list[tuple[int, int]],
        image_size: tuple[int, int] | None,
    ) -> None:
        """Match this frame's detections of tentative tracks without an heir claim against the exited
        tracks, before they are confirmed (``reentry_match``: while the view settles, or always; and
        ``reentry_retry_cut``: those born in a box the border cut)."""
        tracks = self._tracks
        open_ = [(i, d) for i, d in matched if tracks[i].heir_of is None]
        if not open_:
            return
        by_det = {d: i for i, d in open_}
        for d, rec in self._reentries(preds, boxes, embs, list(by_det), image_size, set()).items():
            tracks[by_det[d]].heir_of = rec

    def _camera_coast(self, t: _TrackRecord) -> tuple[float, float]:
        """Where the image velocity of a lost track's last matched detections has carried it by now."""
        t0, x0, y0 = t.img_track[0]
        t1, x1, y1 = t.img_track[-1]
        span, dt = t1 - t0, self._clock - t1
        if span <= 0:
            return x1, y1
        return x1 + (x1 - x0) / span * dt, y1 + (y1 - y0) / span * dt

    def _prepare_memory(self, preds: _Predictions, hm: np.ndarray | None) -> None:
        """Fill ``preds`` with every track's remembered size and the lost tracks' still boxes, after
        carrying the last-seen points into the current image through ``hm`` (None: they stay put)."""
        cfg = self.cfg
        tracks = self._tracks
        if not cfg.size_memory and cfg.lost_hypotheses == "coast":
            return
        mem = np.array([t.memory_wh for t in tracks], dtype=float).reshape(-1, 2)
        known = ~np.isnan(mem[:, 0])
        preds.memory_wh = mem
        if cfg.lost_hypotheses != "coast+still":
            return
        seen = [i for i, t in enumerate(tracks) if t.last_seen is not None]
        if not seen:
            return
        pts = np.array([tracks[i].last_seen for i in seen], dtype=float)
        if hm is not None:
            uvw = pts @ hm[:, :2].T + hm[:, 2]
            ok = np.abs(uvw[:, 2]) > 1e-9
            pts[ok] = uvw[ok, :2] / uvw[ok, 2:3]
        for k, i in enumerate(seen):
            t = tracks[i]
            t.last_seen = (float(pts[k, 0]), float(pts[k, 1]))
            if t.state is TrackState.LOST:
                wh = mem[i] if known[i] else self._means[i, 2:4]
                preds.still[i] = _means_to_xyxy(np.concatenate([pts[k], wh])[None])[0]

    def _drop(self, rec: _TrackRecord) -> None:
        keep = [i for i, t in enumerate(self._tracks) if t is not rec]
        self._tracks = [self._tracks[i] for i in keep]
        self._means, self._covs = self._means[keep], self._covs[keep]

    def _associate(
        self,
        preds: _Predictions,
        track_idx: list[int],
        det_boxes: np.ndarray,
        det_idx: np.ndarray | list[int],
        thresh: float,
    ) -> tuple[list[tuple[int, int]], list[int], list[int]]:
        det_idx = list(det_idx)
        if not track_idx or not det_idx:
            return [], list(track_idx), det_idx
        cfg = self.cfg
        dets = det_boxes[det_idx]
        n = len(track_idx)
        # Every hypothesis's boxes go through one cost call (its Python overhead, not the arithmetic,
        # dominates at these sizes): world-fixed, camera-fixed, both again at the remembered sizes,
        # and the lost tracks' still boxes.
        hyps = [preds.world[track_idx]] + ([preds.camera[track_idx]] if preds.camera is not None else [])
        blocks = list(hyps)
        known = None
        if cfg.size_memory and preds.memory_wh is not None:
            wh = preds.memory_wh[track_idx]
            known = ~np.isnan(wh[:, 0])
            if known.any():
                for h in hyps:
                    centre = (h[known, :2] + h[known, 2:]) / 2
                    blocks.append(np.concatenate([centre - wh[known] / 2, centre + wh[known] / 2], axis=1))
            else:
                known = None
        rows = [r for r, i in enumerate(track_idx) if i in preds.still]
        if rows:
            blocks.append(np.array([preds.still[track_idx[r]] for r in rows]))
        # A track matched once has no velocity yet, so its next box may be anywhere its first motion
        # takes it (new_track_distance_scale); the floor goes with each block's rows.
        young = np.array([self._tracks[i].hits <= 1 for i in track_idx])
        floor = np.where(young, cfg.distance_min_px * cfg.new_track_distance_scale, cfg.distance_min_px)
        floors = [floor] * len(hyps) + ([floor[known]] * len(hyps) if known is not None else [])
        floors += [floor[rows]] if rows else []
        c_all = association_cost(np.concatenate(blocks), dets, cfg.cost, np.concatenate(floors))
        costs = [c_all[k * n : (k + 1) * n] for k in range(len(hyps))]
        off = len(hyps) * n
        if known is not None:  # size memory: a pair pays the worse of the two sizes
            nk = int(known.sum())
            for c in costs:
                c[known] = np.maximum(c[known], c_all[off : off + nk])
                off += nk
        cost, camera_better = costs[0], None
        if len(costs) > 1:  # match on the cheaper of the two predictions
            camera_better = costs[1] < cost
            cost = np.minimum(cost, costs[1])
        still_better = None
        if rows:  # lost tracks: also where they were last seen (the still box is the remembered size)
            cost_still = np.full_like(cost, np.inf)
            cost_still[rows] = cfg.still_penalty + c_all[off : off + len(rows)]
            still_better = cost_still < cost
            cost = np.minimum(cost, cost_still)
        if known is not None and cfg.size_cost_weight > 0:
            # A tie-breaker between near-equal pairs: IoU barely prices a small box inside a big
            # track's box, or a big one around a small track's.
            det_area = np.maximum((dets[:, 2] - dets[:, 0]) * (dets[:, 3] - dets[:, 1]), 1e-6)
            mem = wh[known]  # the remembered sizes fetched for the size-memory blocks above
            ratio = det_area[None, :] / np.maximum(mem[:, 0] * mem[:, 1], 1e-6)[:, None]
            cost[known] += cfg.size_cost_weight * np.abs(0.5 * np.log(ratio))
        m, ur, uc = linear_assignment(cost, thresh, most_matches=cfg.assignment == "most_matches")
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

    def _outputs(self) -> list[Track]:
        cfg = self.cfg
        out: list[Track] = []
        boxes = _means_to_xyxy(self._means)
        vel = self._means[:, 4:6].tolist()
        for i, t in enumerate(self._tracks):
            # A confirmed track that missed this frame has already turned LOST.
            if (t.state is TrackState.TENTATIVE and not cfg.output_tentative) or (
                t.state is TrackState.LOST
                and (not cfg.output_lost or self._awaits_refind(t) or self._parked(t) or self._behind(t))
            ):
                continue
            prev = t.last_output
            box = boxes[i]
            if cfg.output_box == "detection" and t.last_det is not None:
                box = t.last_det
            tr = Track(
                track_id=t.track_id,
                box=box,
                score=t.score,
                state=t.state,
                age=t.age,
                hits=t.hits,
                time_since_update=t.time_since_update,
                velocity=(vel[i][0], vel[i][1]),
            )
            if prev is not None:
                tr.label, tr.label_confidence = prev.label, prev.label_confidence
                tr.class_scores, tr.class_locked = dict(prev.class_scores), prev.class_locked
            t.last_output = tr
            out.append(tr)
        return out
