"""Track state: the per-track record and its life cycle, shared by the core and the policies.

The bottom of the tracking package: it imports nothing from the tracker, and the core
(:mod:`perception.tracking.byte`) and every policy (:mod:`perception.tracking.policies`) import it.
A record holds what BYTE needs (ID, life cycle, hits, last box) and one small section per memory a
policy keeps: where a lost track may come back (:class:`ExitState`), inside which neighbour's box it
went (:class:`MergeState`), how it moved in the image and
against the world (:class:`MotionHistory`), and its typical size and look (:class:`Memory`).
"""

from __future__ import annotations

from bisect import bisect_left, insort
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from perception.types import Track, TrackState

SIZE_HISTORY = 15  # matched detection sizes kept per track
MIN_SIZE_SAMPLES = 3  # fewer than this: the Kalman size stands in for the remembered one
APPEARANCE_RATE = 0.2  # weight of the newest detection in a track's running appearance
MIN_APPEARANCE_SAMPLES = 5  # fewer than this: a track's appearance spread is not known

ExitPoint = tuple[float, float, float, float]  # cx, cy (clipped to the frame), w, h where it was lost


def median(values: deque[float] | list[float]) -> float:
    """Median of a short history (plain Python: np.median costs ~15 us per call, this ~1 us)."""
    return _sorted_median(sorted(values))


def _sorted_median(v: list[float]) -> float:
    n = len(v)
    return v[n // 2] if n % 2 else (v[n // 2 - 1] + v[n // 2]) / 2


@dataclass
class Memory:
    """Sizes and look of a track's recent matched detections."""

    recent_w: deque[float] = field(default_factory=lambda: deque(maxlen=SIZE_HISTORY))
    recent_h: deque[float] = field(default_factory=lambda: deque(maxlen=SIZE_HISTORY))
    wh: tuple[float, float] = (float("nan"), float("nan"))  # their median; NaN while too few
    appearance: np.ndarray | None = None  # running mean of ``Detection.embedding``
    appearance_var: np.ndarray | None = None  # running variance about it, per channel
    appearance_n: int = 0
    # recent_w and recent_h kept sorted as well: the median of every matched track, every frame,
    # without sorting the histories again.
    _sorted_w: list[float] = field(default_factory=list, repr=False)
    _sorted_h: list[float] = field(default_factory=list, repr=False)

    def add_size(self, w: float, h: float) -> None:
        """Fold one matched detection's size into the history and refresh the median."""
        # _slide and _sorted_median inlined: this runs for every matched track every frame.
        rw, rh, sw, sh = self.recent_w, self.recent_h, self._sorted_w, self._sorted_h
        if len(rw) == SIZE_HISTORY:
            del sw[bisect_left(sw, rw[0])]
            del sh[bisect_left(sh, rh[0])]
        rw.append(w)
        rh.append(h)
        insort(sw, w)
        insort(sh, h)
        n = len(sw)
        if n >= MIN_SIZE_SAMPLES:
            k = n // 2
            self.wh = (sw[k], sh[k]) if n % 2 else ((sw[k - 1] + sw[k]) / 2, (sh[k - 1] + sh[k]) / 2)

    def typical_size(self) -> tuple[float, float] | None:
        """Median size of the recent detections (any count), None before the first."""
        if not self.recent_w:
            return None
        return _sorted_median(self._sorted_w), _sorted_median(self._sorted_h)

    def add_appearance(self, emb: np.ndarray) -> None:
        """Fold one matched detection's appearance into the running mean and variance."""
        emb = np.asarray(emb, dtype=float)
        if self.appearance is None:
            self.appearance, self.appearance_var = emb.copy(), np.zeros_like(emb)
        else:
            diff = emb - self.appearance
            self.appearance = self.appearance + APPEARANCE_RATE * diff
            self.appearance_var = (1 - APPEARANCE_RATE) * (self.appearance_var + APPEARANCE_RATE * diff**2)
        self.appearance_n += 1

    @staticmethod
    def add_appearances(memories: list[Memory], embs: list[np.ndarray]) -> None:
        """:meth:`add_appearance` of each memory with its embedding, the running ones in one batch
        (the same arithmetic row by row: per-record numpy calls on 3-vectors cost more than it)."""
        pairs = list(zip(memories, embs, strict=True))
        running = [(m, e) for m, e in pairs if m.appearance is not None]
        one_by_one = [(m, e) for m, e in pairs if m.appearance is None]
        if len(running) < 2:
            one_by_one += running
        else:
            try:
                e = np.array([x for _, x in running], dtype=float)
                a = np.array([m.appearance for m, _ in running])
                v = np.array([m.appearance_var for m, _ in running])
                ok = e.ndim == 2 and e.shape == a.shape == v.shape
            except ValueError:  # ragged
                ok = False
            if not ok:
                one_by_one += running
            else:
                diff = e - a
                a = a + APPEARANCE_RATE * diff
                v = (1 - APPEARANCE_RATE) * (v + APPEARANCE_RATE * diff**2)
                for (m, _), ar, vr in zip(running, a, v, strict=True):
                    m.appearance, m.appearance_var = ar, vr
                    m.appearance_n += 1
        for m, x in one_by_one:
            m.add_appearance(x)

    def appearance_spread(self) -> float:
        """Norm of the per-channel standard deviation of its appearance, NaN until enough samples."""
        if self.appearance_var is None or self.appearance_n < MIN_APPEARANCE_SAMPLES:
            return float("nan")
        return float(np.sqrt(self.appearance_var.sum()))


@dataclass
class MotionHistory:
    """How a track moved while it was seen, in the image and against the world."""

    # (clock, cx, cy) of the last matched detections, never warped: a lost track's camera-fixed
    # coast (a target the camera follows goes on moving in the image) extrapolates them.
    img_track: deque[tuple[float, float, float]] = field(default_factory=lambda: deque(maxlen=6))
    # (clock, image dx, dy, world dx, dy) of consecutive hits: the image step less the camera's
    # motion at the point is the target's motion against the world.
    steps: deque[tuple[float, float, float, float, float]] = field(default_factory=lambda: deque(maxlen=60))
    last_seen: tuple[float, float] | None = None  # last matched centre, carried into the current image

    def forget_camera_fixed(self) -> None:
        """Drop what only means something in the old view (after a jump of the view)."""
        self.img_track.clear()
        self.steps.clear()


@dataclass
class ExitState:
    """Where a lost track may come back: the cues the re-find and re-entry policies match against."""

    point: ExitPoint | None = None  # camera-fixed cue (cx or cy NaN: none) and the size to expect
    time: float = 0.0  # tracker clock when it was lost
    in_view: bool = False  # lost inside the view (re-find) rather than at or beyond the border
    # Where it left, as a homogeneous image point carried by every frame's homography and never
    # divided through: exact however far the camera turns (w < 0: behind the camera).
    ray: np.ndarray | None = None
    ray_in_view_since: float | None = None  # clock since when the carried point is inside the view
    held_edge: tuple[float, float] | None = None  # the edge it left by, held back (world-still exit)
    ray_refuted: bool = False  # the carried point was in view without it: it flew on
    # Image diagonals the camera motion has moved the view since it left (counted while the
    # re-entry's swept gate is on): how far its carried point may have drifted.
    swept: float = 0.0

    def clear(self) -> None:
        """Forget every cue (a match, or a fresh loss)."""
        self.point, self.ray, self.ray_in_view_since = None, None, None
        self.held_edge, self.ray_refuted, self.swept = None, False, 0.0


@dataclass
class MergeState:
    """A lost track whose box went inside a neighbour's detection (two targets seen as one box)."""

    holder: TrackRecord  # the track that took the shared detection
    since: float  # tracker clock when it went inside
    velocity: tuple[float, float]  # its own image velocity then, px/s
    holder_velocity: tuple[float, float]  # the holder's then
    size: float  # its typical sqrt(w h) then, px
    holder_size: float  # the holder's


@dataclass
class TrackRecord:
    """Internal state of one track (the public view is :class:`perception.types.Track`)."""

    track_id: int
    state: TrackState
    score: float
    hits: int = 1
    age: int = 0
    time_since_update: int = 0
    last_update_time: float = 0.0  # tracker clock of the last matched (or first) detection
    last_output: Track | None = None
    last_det: np.ndarray | None = None  # the detection matched this frame (None when missed)
    claimed: bool = False  # a tentative heir has claimed this lost track's ID
    heir_of: TrackRecord | None = None  # for a tentative heir: the lost track whose ID it will take
    memory: Memory = field(default_factory=Memory)
    motion: MotionHistory = field(default_factory=MotionHistory)
    exit: ExitState = field(default_factory=ExitState)
    merge: MergeState | None = None  # lost inside a neighbour's box (re-find policy)
    # Its velocity is still the filter's prior (zero): no two consecutive hits since it was born or
    # restarted at rest (it left the view, or was found where it stood).
    at_rest: bool = True

    def hit(self, box: np.ndarray, score: float, clock: float, copy: bool = True) -> None:
        """Book-keeping of a match (the Kalman update is the core's); ``copy=False`` keeps ``box``
        itself (a caller's fresh array)."""
        self.score = score
        self.hits += 1
        self.time_since_update = 0
        self.last_update_time = clock
        self.exit.point = None
        self.exit.in_view = False
        self.merge = None
        self.last_det = box.copy() if copy else box

    def lost_for(self, clock: float) -> float:
        """Seconds since its last match."""
        return clock - self.last_update_time


# Arithmetic on tens of rows costs numpy's per-call overhead, and more when an operand is a column
# slice of a row-major array (one short inner loop per row): the conversions below work on
# coordinate rows, (4, N) arrays, and take their scalars as 0-d arrays (a Python float costs more
# per call). Same operations, same order, so the same values.
_HALF = np.array(0.5)
_ONE = np.array(1.0)
_TWO = np.array(2.0)
_CENTRE_TWICE_SIZE_TWICE = np.array([0, 1, 0, 1, 2, 3, 2, 3])
_MINUS_MINUS_PLUS_PLUS = np.array([-1.0, -1.0, 1.0, 1.0])[:, None]


def xyxy_to_cxcywh(b: np.ndarray) -> np.ndarray:
    """(N, 4) xyxy boxes as (cx, cy, w, h) (a transposed view of (4, N) rows)."""
    bt = np.array(np.asarray(b, dtype=float).reshape(-1, 4).T, order="C")  # (4, N) coordinate rows
    out = np.empty((4, bt.shape[1]))
    np.add(bt[:2], bt[2:], out=out[:2])
    np.divide(out[:2], _TWO, out=out[:2])
    np.subtract(bt[2:], bt[:2], out=out[2:])
    return out.T


def means_to_xyxy(means: np.ndarray) -> np.ndarray:
    """xyxy boxes of (N, >=4) Kalman means, at least 1 px wide and high (a transposed view of
    (4, N) coordinate rows, which the cost's coordinate rows then take without a copy)."""
    if len(means) == 0:
        return np.zeros((0, 4))
    g = means.T[_CENTRE_TWICE_SIZE_TWICE]  # (8, N) rows: cx, cy, cx, cy, w, h, w, h
    half = np.maximum(g[4:], _ONE)
    np.divide(half, _TWO, out=half)
    np.multiply(half, _MINUS_MINUS_PLUS_PLUS, out=half)  # c - half is c + (-half), to the bit
    np.add(g[:4], half, out=half)
    return half.T


def cut_by_border(boxes: np.ndarray, image_size: tuple[int, int] | None, tol_px: float) -> np.ndarray:
    """(N, 2) whether each xyxy box reaches the left/right and the top/bottom border (within
    ``tol_px``); all False when ``tol_px`` is 0 or the frame size is unknown."""
    b = np.asarray(boxes, dtype=float).reshape(-1, 4)
    if tol_px <= 0 or image_size is None:
        return np.zeros((len(b), 2), dtype=bool)
    w, h = image_size
    # Both axes at once: the left/top corner near the near borders, the right/bottom near the far ones.
    return (b[:, :2] <= tol_px) | (b[:, 2:] >= np.array([w - tol_px, h - tol_px]))


def valid_boxes(boxes: np.ndarray) -> np.ndarray | None:
    """Which (N, 4) xyxy boxes are finite with positive width and height; None when all are."""
    if len(boxes):
        # Usually every box is: two reductions of the sizes say so (a NaN or an infinite corner
        # makes a size NaN or infinite and fails them), else the box-by-box test.
        wh = boxes[:, 2:] - boxes[:, :2]
        if np.minimum.reduce(wh, axis=None) > 0 and np.maximum.reduce(wh, axis=None) < np.inf:
            return None
    return np.isfinite(boxes).all(axis=1) & (boxes[:, 2:] > boxes[:, :2]).all(axis=1)
