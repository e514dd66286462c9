"""Births policy: which detections nobody took start tracks, and which start them confirmed.

BYTE starts a track from a leftover high-score detection (score >= ``new_track_thresh``) and
confirms it at its ``min_hits``-th hit; a faint target (an airplane far off, a small drone against
clutter) whose detections stay below that threshold is never tracked, however steadily it is seen.
This policy adds two births to BYTE's:

- **persistent chains**: a detection below ``new_track_thresh`` (at least ``min_score``) that no
  track took starts a *chain*, which the policy extends frame by frame with the leftover detection
  where the chain's own velocity, carried by the camera motion, predicts it, at a consistent size.
  A chain seen in every frame is born as a confirmed track by ``rule``: ``window``, seen for
  ``persist_s`` with its detections over that time scoring ``min_mean_score`` on average (one
  frame's score is a noisy measurement, the mean of many a steadier one, so a lower bar on it adds
  few false tracks); ``evidence``, once its detections' excess over ``evidence_floor``, summed over
  time, reaches ``evidence_s`` (a sequential test: a chain scoring well is born in a few frames,
  one near the floor late or never); ``either``, whichever comes first. A one-frame blip never
  lasts; a detection that jumps around breaks its chain every frame.
  Chains are not tracks: they are never output, matched by the BYTE stages, or heirs of lost tracks
  before they are born.
- **first frame** (ByteTrack's activation): tracks started on the tracker's first frame are
  confirmed at once, where there is no earlier frame to have confirmed them on.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from perception.tracking.config import BirthsConfig
from perception.tracking.costs import linear_assignment
from perception.tracking.kalman import BoxKalman
from perception.tracking.motion import CoordinatesTransformation
from perception.tracking.state import xyxy_to_cxcywh

# The distance gate scales with the box, but never below this: a few-pixel box jitters by pixels.
_MIN_GATE_SIZE_PX = 8.0


class FrameDetections(Protocol):
    """What the policy reads of the tracker's frame."""

    boxes: np.ndarray  # (D, 4) xyxy of every detection
    scores: np.ndarray  # (D,)
    low: list[int]  # the low-score detections no confirmed track took
    motion: CoordinatesTransformation | None  # previous image -> this one; None: static
    jump: bool  # the view jumped


@dataclass
class Births:
    """One frame's births: the detections that start tracks and how each starts."""

    new: list[int] = field(default_factory=list)  # detection indices, in birth order
    confirmed: set[int] = field(default_factory=set)  # those born confirmed
    velocity: dict[int, tuple[float, float]] = field(default_factory=dict)  # px/s, where known


@dataclass
class _Chain:
    """Consecutive leftover detections of what may be one faint target."""

    cx: float  # centre of its last detection, carried into the current image by the camera motion
    cy: float
    size: float  # sqrt(w h) of its last detection
    since: float  # the policy's clock at its first detection
    recent: deque[tuple[float, float]]  # (clock, score) of its detections within persist_s
    evidence: float = 0.0  # sum of (score - evidence_floor) x frame interval over its detections
    hits: int = 1
    vx: float | None = None  # px/s in the current image; None until its second detection
    vy: float | None = None

    def mean_score(self) -> float:
        """Mean score of its detections within the window."""
        return sum(s for _, s in self.recent) / len(self.recent)


def _off_tracks(boxes: np.ndarray, dets: list[int], tracks: np.ndarray) -> list[int]:
    """The detections of ``dets`` whose centre lies inside none of the (N, 4) xyxy ``tracks``."""
    if not len(tracks):
        return dets
    c = (boxes[dets, :2] + boxes[dets, 2:]) / 2
    inside = (c[:, None, :] >= tracks[None, :, :2]) & (c[:, None, :] <= tracks[None, :, 2:])
    covered = inside.all(axis=2).any(axis=1)
    return [d for d, cov in zip(dets, covered.tolist(), strict=True) if not cov]


class BirthPolicy:
    """Chooses each frame's births (:meth:`select`) and keeps the persistent chains."""

    def __init__(self, cfg: BirthsConfig, new_track_thresh: float) -> None:
        self.cfg = cfg
        self.new_track_thresh = new_track_thresh
        self.reset()

    def reset(self) -> None:
        """Forget every chain; the next frame is a first frame again."""
        self._chains: list[_Chain] = []
        self._frames = 0
        self._clock = 0.0

    def select(
        self, frame: FrameDetections, left_high: list[int], dt: float, track_boxes: Callable[[], np.ndarray]
    ) -> Births:
        """This frame's births among the detections no track took (``left_high``, the high ones, and
        ``frame.low``); ``dt`` is the time since the last frame, ``track_boxes`` gives the (N, 4) xyxy
        boxes of the tracks not lost. Called once per frame."""
        cfg = self.cfg
        self._frames += 1
        self._clock += dt
        scores = frame.scores
        leftover = left_high + frame.low
        out = Births(new=[d for d in leftover if scores[d] >= self.new_track_thresh])
        if cfg.min_hits <= 1 or (self._frames == 1 and cfg.first_frame):
            out.confirmed.update(out.new)
        if frame.jump:  # chains are camera-fixed memory, meaningless in the new view
            self._chains = []
        if not cfg.persistent:
            return out
        faint = [d for d in leftover if cfg.min_score <= scores[d] < self.new_track_thresh]
        if faint:  # a faint box centred on a tracked target is a second box of it, not a newcomer
            faint = _off_tracks(frame.boxes, faint, track_boxes())
        if not faint and not self._chains:  # nothing to extend or start
            return out
        for d, chain in self._extend(frame.boxes, scores, faint, frame.motion, dt).items():
            # Two chains on one target (the detector's duplicate boxes) reaching the bar together,
            # or a chain on a target starting an ordinary track this frame: one birth.
            if out.new and not _off_tracks(frame.boxes, [d], frame.boxes[out.new]):
                continue
            out.new.append(d)
            out.confirmed.add(d)
            out.velocity[d] = (chain.vx or 0.0, chain.vy or 0.0)
        return out

    @staticmethod
    def initiate(kf: BoxKalman, boxes: np.ndarray, births: Births) -> tuple[np.ndarray, np.ndarray]:
        """Kalman states of the births, in ``births.new`` order: at rest, or at their chain's velocity."""
        means, covs = kf.initiate(xyxy_to_cxcywh(boxes[births.new]))
        if births.velocity:
            means[:, 4:6] = [births.velocity.get(d, (0.0, 0.0)) for d in births.new]
        return means, covs

    def _extend(
        self,
        boxes: np.ndarray,
        scores: np.ndarray,
        dets: list[int],
        motion: CoordinatesTransformation | None,
        dt: float,
    ) -> dict[int, _Chain]:
        """Link the chains to ``dets`` (a chain that finds no detection ends, a detection no chain
        takes starts one); returns the chains born this frame, by detection."""
        cfg, clock = self.cfg, self._clock
        z = xyxy_to_cxcywh(boxes[dets]) if dets else np.zeros((0, 4))
        sizes = np.sqrt(np.maximum(z[:, 2] * z[:, 3], 0.0))
        chains = self._chains
        centres = np.array([[c.cx, c.cy] for c in chains]) if chains else np.zeros((0, 2))
        if chains and motion is not None:
            centres = motion.warp_points(centres)
            for c, (px, py) in zip(chains, centres.tolist(), strict=True):
                c.cx, c.cy = px, py
        matches: list[tuple[int, int]] = []
        if chains and dets:
            pred = centres.astype(np.float64)  # a copy: the velocity step below adds in place
            young = np.array([c.vx is None for c in chains])
            vel = np.array([(0.0, 0.0) if c.vx is None else (c.vx, c.vy) for c in chains])
            pred += vel * dt
            size = np.array([c.size for c in chains])
            # The second detection of a chain has no velocity to be predicted by: twice the gate.
            gate = cfg.max_shift * np.maximum(size, _MIN_GATE_SIZE_PX) * np.where(young, 2.0, 1.0)
            dist = np.hypot(pred[:, :1] - z[None, :, 0], pred[:, 1:] - z[None, :, 1])
            ratio = np.maximum(size[:, None], 1e-6) / np.maximum(sizes[None, :], 1e-6)
            consistent = np.maximum(ratio, 1.0 / ratio) <= cfg.max_size_ratio
            matches, _, _ = linear_assignment(np.where(consistent, dist / gate[:, None], np.inf), 1.0)
        kept: list[_Chain] = []
        born: dict[int, _Chain] = {}
        for k, j in matches:
            c, (cx, cy, _, _), score = chains[k], z[j], float(scores[dets[j]])
            if dt > 0:
                vx, vy = (cx - c.cx) / dt, (cy - c.cy) / dt
                # A short running mean: the boxes of a faint target jitter frame to frame.
                c.vx = vx if c.vx is None else 0.5 * (c.vx + vx)
                c.vy = vy if c.vy is None else 0.5 * (c.vy + vy)
            c.cx, c.cy, c.size, c.hits = float(cx), float(cy), float(sizes[j]), c.hits + 1
            c.recent.append((clock, score))
            while c.recent[0][0] < clock - cfg.persist_s - 1e-6:
                c.recent.popleft()
            c.evidence += (score - cfg.evidence_floor) * dt
            # Three detections at least: the third is the first its velocity had to predict.
            if c.hits >= 3 and self._ready(c):
                born[dets[j]] = c
            else:
                kept.append(c)
        taken = {j for _, j in matches}
        for j, d in enumerate(dets):
            if j not in taken:
                cx, cy = float(z[j, 0]), float(z[j, 1])
                score = float(scores[d])
                chain = _Chain(cx, cy, float(sizes[j]), clock, deque([(clock, score)]))
                chain.evidence = (score - cfg.evidence_floor) * dt
                kept.append(chain)
        self._chains = kept
        return born

    def _ready(self, c: _Chain) -> bool:
        """Whether the chain has shown enough to be born, by the configured rule."""
        cfg = self.cfg
        # Score above the floor accumulates with time seen: a sequential test in which a chain
        # scoring well is born in a few frames and one near the floor waits long or forever.
        evidence = c.evidence >= cfg.evidence_s - 1e-12
        if cfg.rule == "evidence":
            return evidence
        window = self._clock - c.since >= cfg.persist_s - 1e-6 and c.mean_score() >= cfg.min_mean_score
        return window or (cfg.rule == "either" and evidence)
