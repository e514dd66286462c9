"""Re-entry policy: tracks that left the view wait for a newcomer to take their ID.

A track lost at (or beyond) the image border keeps an exit cue: the camera-fixed point where it left
(a camera that follows its target sees it come back at the same edge) and, carried by every frame's
camera motion as a homogeneous point, where that point is now (a camera that swept away and back,
or turned full circle). It stays in the ordinary association for ``max_s``, then waits only for an
heir (:mod:`perception.tracking.policies.heirs`) up to ``wait_s``.

Which cue it waits at depends on how it left. One that held still in the world while the camera
turned away (its image motion was the camera's, ``exit_world_frac``) waits only where its point is
carried: the edge where it left is where the sweep brings the next target in. The camera-fixed cue
expires after ``exit_camera_max_s``. A carried point that has been in view for ``exit_refute_s``
with nobody found there refutes the track (it did not hold still): past ``max_s`` it is dropped,
within it the edge it left by is its cue again (``exit_edge_on_refute``).

The policy also counts how far the camera motion has moved the view since each track left: the heir
match may take, as a lone candidate, an exited track whose carried point has drifted out of its gate
by up to ``gate_per_sweep`` of the diagonal per diagonal swept.

A jump of the view (a gimbal step: the homography moves the image centre by more than
``view_jump_frac`` of the diagonal) voids every camera-fixed cue, and tracks it carries out of the
image become exited ones whose only cue is their carried point.
"""

from __future__ import annotations

import math

import numpy as np

from perception.tracking.association import Predictions
from perception.tracking.config import MotionConfig, ReentryConfig
from perception.tracking.motion import HomographyTransformation
from perception.tracking.policies.heir_match import exit_point
from perception.tracking.state import ExitPoint, TrackRecord
from perception.types import TrackState

# Looked up once: an enum class attribute costs ~0.2 us, and the loops test every track.
_LOST = TrackState.LOST
_EXIT_MOTION_S = 1.0  # s of consecutive hits that say how a track leaving the view moved
_MIN_EXIT_STEP_PX = 0.5  # px a frame: slower image motion at exit says nothing about who moved it


def unit_ray(cx: float, cy: float) -> np.ndarray:
    """Image point (cx, cy) as a unit-length homogeneous vector."""
    return np.array([cx, cy, 1.0]) / float(np.hypot(np.hypot(cx, cy), 1.0))


def _turned_away(ray: np.ndarray, image_size: tuple[int, int] | None, frames: float) -> bool:
    """Whether a carried exit ray lies behind the camera, or more than ``frames`` frame widths
    (heights) outside a view of ``image_size`` (unknown size: behind only)."""
    x, y, z = ray.tolist()
    if z <= 1e-9:
        return True
    if image_size is None:
        return False
    w, h = image_size
    u, v = x / z, y / z
    return u < -frames * w or u > (1 + frames) * w or v < -frames * h or v > (1 + frames) * h


def _side_along_edge(cx: float, cy: float, image_size: tuple[int, int]) -> int:
    """Which side of a box coming back at exit point (cx, cy) the border leaves whole: 1 (its height)
    at the left or right edge, 0 (its width) at the top or bottom; the other is cut while it enters."""
    w, h = image_size
    return 1 if min(cx, w - cx) <= min(cy, h - cy) else 0


class ReentryPolicy:
    """Exit cues of tracks that left the view, and when they are matched, parked and dropped."""

    def __init__(self, cfg: ReentryConfig, motion: MotionConfig) -> None:
        self.cfg = cfg
        self.jump_frac = motion.view_jump_frac

    @property
    def enabled(self) -> bool:
        return self.cfg.max_s > 0

    def border_exit(self, box: np.ndarray, image_size: tuple[int, int] | None) -> ExitPoint | None:
        """Where a just-lost track left the view, or None when it was lost inside it (or the frame
        size is unknown)."""
        return exit_point(box, image_size, self.cfg.border_frac) if image_size is not None else None

    def on_exit(
        self, t: TrackRecord, i: int, means: np.ndarray, box: np.ndarray, at: ExitPoint, image_size
    ) -> None:
        """Note the exit cues of track ``t`` (row ``i`` of ``means``), lost at ``box`` by the border."""
        if self._left_with_world(t, image_size):  # it comes back only where the camera motion carries it
            if self.cfg.exit_edge_on_refute:
                t.exit.held_edge = (at[0], at[1])
            at = (float("nan"), float("nan"), at[2], at[3])
        typical = t.memory.typical_size()
        if typical is not None:
            # The Kalman size follows the boxes the frame clips as the target leaves, down to a
            # sliver, which the size gate would hold against its full-size return.
            at = (at[0], at[1], *(self._exit_side(a, b) for a, b in zip(at[2:], typical, strict=True)))
        t.exit.point = at
        t.exit.ray = unit_ray((box[0] + box[2]) / 2, (box[1] + box[3]) / 2)
        # Out of view nothing corrects the velocity: hold it still in the world instead of
        # extrapolating it for seconds.
        means[i, 4:] = 0.0
        t.at_rest = True

    def _exit_side(self, predicted: float, typical: float) -> float:
        """One side of the size an exited track is expected back at: the predicted box's, at least
        its typical detected size, but the typical size where the prediction is over
        ``exit_size_max_ratio`` times it (a prediction stretched by a sharp warp, not a size)."""
        k = self.cfg.exit_size_max_ratio
        return typical if k > 0 and predicted > k * typical else max(predicted, typical)

    def parked(self, t: TrackRecord, clock: float) -> bool:
        """Out of view past ``max_s``: it waits only for an heir."""
        return t.exit.point is not None and not t.exit.in_view and clock - t.exit.time > self.cfg.max_s + 1e-6

    @staticmethod
    def behind(t: TrackRecord) -> bool:
        """Its carried exit point has turned behind the camera: its warped Kalman state means nothing."""
        return t.exit.ray is not None and t.exit.ray[2] <= 1e-9

    def window(self) -> float:
        """Seconds an exited track is kept."""
        return max(self.cfg.max_s, self.cfg.wait_s)

    def camera_cue_expired(self, t: TrackRecord, clock: float) -> bool:
        """Gone so long that only the carried point is a cue."""
        m = self.cfg.exit_camera_max_s
        return m > 0 and not t.exit.in_view and clock - t.exit.time > m + 1e-6

    def edge_hypotheses(
        self,
        preds: Predictions,
        tracks: list[TrackRecord],
        clock: float,
        image_size: tuple[int, int] | None = None,
    ) -> None:
        """Offer the ordinary association each exited track at the camera-fixed point where it left,
        in place of its still box (for an exited track the same place as its carried prediction), at no
        penalty: re-entry trusts the edge as much as the carried point.

        With compensation the carried prediction of a target that left and comes back by the same
        edge (a camera that pans away from its target and back) is wherever the pan took the world;
        without this it could only come back as an heir, after a newborn track is confirmed."""
        if not self.cfg.edge_hypothesis:
            return
        for i, t in enumerate(tracks):
            if t.state is not _LOST:
                continue
            e = t.exit
            if e.point is not None and not e.in_view:
                preds.exited.add(i)
            if (
                t.claimed
                or e.in_view
                or e.point is None
                or math.isnan(e.point[0])
                or self.parked(t, clock)
                or self.camera_cue_expired(t, clock)
            ):
                continue
            cx, cy, w, h = e.point
            preds.still[i] = np.array([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2])
            preds.edge.add(i)
            if image_size is not None:
                preds.edge_side[i] = _side_along_edge(cx, cy, image_size)
        preds.edge_max_size_ratio = self.cfg.edge_max_size_ratio
        if image_size is not None:
            preds.exited_gate_px = self.cfg.max_dist * float(np.hypot(*image_size))

    def carry(
        self,
        tracks: list[TrackRecord],
        motion: HomographyTransformation | None,
        image_size: tuple[int, int] | None = None,
    ) -> None:
        """Move every exit ray into the current image (kept homogeneous at unit length). Once a ray
        lies more than ``exit_camera_max_turn`` frame sizes outside the view (or behind the camera),
        the camera has turned away from where its track left: the edge it left by is no cue of it any
        more, even after the camera turns back."""
        if motion is None:
            return
        turn = self.cfg.exit_camera_max_turn
        swept = self._swept_step(motion, image_size) if self.cfg.gate_per_sweep > 0 else 0.0
        for t in tracks:
            e = t.exit
            if e.ray is None:
                e.swept = 0.0
                continue
            e.swept += swept
            r = motion.matrix @ e.ray
            n = float(np.linalg.norm(r))
            e.ray = r / n if n > 0 and np.isfinite(n) else None
            if (
                turn > 0
                and e.ray is not None
                and e.point is not None
                and self._turned_from(t, image_size, turn)
            ):
                e.point = (math.nan, math.nan, e.point[2], e.point[3])
                e.held_edge = None

    def _swept_step(self, motion: HomographyTransformation, image_size: tuple[int, int] | None) -> float:
        """How far this frame's camera motion moves the image centre, in image diagonals, when the
        gate grows with it (a step behind the camera, or an undefined one, counts as one diagonal)."""
        if image_size is None:
            return 0.0
        shift = motion.centre_shift(image_size) / float(np.hypot(*image_size))
        return min(shift, 1.0) if math.isfinite(shift) else 1.0

    def _turned_from(self, t: TrackRecord, image_size: tuple[int, int] | None, turn: float) -> bool:
        """Whether the camera has turned away from where track ``t`` left, which it moved out of the
        view by (a track that kept up with the camera may still be at the edge it left by)."""
        e = t.exit
        return _turned_away(e.ray, image_size, turn) and (math.isnan(e.point[0]) or self._camera_moved_it(t))

    def refute(self, tracks: list[TrackRecord], image_size: tuple[int, int] | None, clock: float) -> set[int]:
        """Indices of the parked tracks whose carried exit point has been in view for
        ``exit_refute_s`` without them: dropped. A track still within ``max_s`` that left holding still
        gets the edge it left by back as its cue instead, after ``exit_edge_refute_s``."""
        cfg = self.cfg
        refuted: set[int] = set()
        if cfg.exit_refute_s <= 0 or image_size is None:
            return refuted
        w, h = image_size
        margin = cfg.border_frac * min(w, h)
        for i, t in enumerate(tracks):
            e = t.exit
            if e.ray is None or t.claimed or t.state is not _LOST:
                continue
            parked = self.parked(t, clock)
            if not parked and (e.held_edge is None or e.ray_refuted):
                continue
            need = cfg.exit_refute_s if parked else cfg.exit_edge_refute_s
            x, y, z = e.ray
            if not (z > 1e-9 and margin < x / z < w - margin and margin < y / z < h - margin):
                e.ray_in_view_since = None
            elif e.ray_in_view_since is None:
                e.ray_in_view_since = clock
            elif clock - e.ray_in_view_since > need + 1e-6:
                if parked:
                    refuted.add(i)
                else:  # it flew on, and may come back by the edge it left
                    e.point = (e.held_edge[0], e.held_edge[1], e.point[2], e.point[3])
                    e.held_edge, e.ray_refuted, e.ray_in_view_since = None, True, None
        return refuted

    def is_jump(self, motion: HomographyTransformation | None, image_size: tuple[int, int] | None) -> bool:
        """Whether the camera motion moves the image centre farther than ``view_jump_frac`` of the
        diagonal, or behind the camera."""
        if motion is None or image_size is None or self.jump_frac <= 0:
            return False
        return motion.centre_shift(image_size) > self.jump_frac * float(np.hypot(*image_size))

    def leave_view_in_jump(
        self,
        tracks: list[TrackRecord],
        means: np.ndarray,
        motion: HomographyTransformation,
        image_size: tuple[int, int],
        clock: float,
    ) -> None:
        """Before a jump of the view is applied: forget camera-fixed memory, and turn every confirmed
        or lost track it carries out of the image into an exited one whose only cue is its ray
        (``means``: the predictions in the previous image)."""
        hm = motion.matrix
        w, h = image_size
        uvw = np.concatenate([means[:, :2], np.ones((len(means), 1))], axis=1) @ hm.T
        nan = float("nan")
        for i, t in enumerate(tracks):
            t.motion.forget_camera_fixed()
            if t.state is TrackState.TENTATIVE:
                continue
            e = t.exit
            x, y, z = uvw[i]
            if z > 1e-9 and 0.0 <= x / z <= w and 0.0 <= y / z <= h and e.ray is None:
                # Still in view: the warped prediction carries it, and a lost one's re-find point
                # goes with the world as well.
                if e.point is not None:
                    ex, ey, ez = hm @ np.array([e.point[0], e.point[1], 1.0])
                    ok = ez > 1e-9
                    e.point = (ex / ez if ok else nan, ey / ez if ok else nan, *e.point[2:])
                continue
            if e.point is not None:  # its place in the old image is someone else's place now
                e.point = (nan, nan, e.point[2], e.point[3])
            e.held_edge = None
            if e.ray is not None:
                continue  # already out of view: its ray goes on through the homographies
            bw, bh = t.memory.wh if not math.isnan(t.memory.wh[0]) else (means[i, 2], means[i, 3])
            if t.state is TrackState.CONFIRMED:
                t.state = TrackState.LOST
                e.time = clock
            e.in_view = False
            t.motion.last_seen = None
            e.point = (nan, nan, float(bw), float(bh))
            e.ray = unit_ray(means[i, 0], means[i, 1])  # carried through the motion right after the warp
            means[i, 4:] = 0.0
            t.at_rest = True

    @staticmethod
    def note_step(
        t: TrackRecord, cx: float, cy: float, motion: HomographyTransformation | None, clock: float
    ) -> None:
        """Record a consecutive hit's step in the image and against the world (the camera motion's
        image of last frame's centre is where a world-fixed target would be now)."""
        left, top, right, bottom = t.last_det.tolist()  # plain floats: numpy scalars cost more per op
        px, py = (left + right) / 2, (top + bottom) / 2
        wx, wy = px, py
        if motion is not None:
            (a, b_, c), (d, e, f), (g, h, i) = motion.rows  # plain floats: ~5x faster than a 3x3 matmul
            u, v, w = a * px + b_ * py + c, d * px + e * py + f, g * px + h * py + i
            if w <= 1e-9:
                t.motion.steps.clear()
                return
            wx, wy = u / w, v / w
        t.motion.steps.append((clock, cx - px, cy - py, cx - wx, cy - wy))

    def _exit_motion(self, t: TrackRecord) -> tuple[float, float, float] | None:
        """(image motion, motion against the world, both in px, and the seconds they span) over
        the last second of consecutive hits of a track leaving the view; None when too few."""
        steps = t.motion.steps
        if len(steps) < 2:
            return None
        end = steps[-1][0]
        recent = np.array([st for st in steps if st[0] >= end - _EXIT_MOTION_S])
        if len(recent) < 2:
            return None
        span = end - recent[0, 0] + (recent[1, 0] - recent[0, 0])  # the first step's own time too
        s = recent[:, 1:].sum(axis=0)
        image, world = float(np.hypot(s[0], s[1])), float(np.hypot(s[2], s[3]))
        if image < _MIN_EXIT_STEP_PX * len(recent):
            return None
        return image, world, span

    def _camera_moved_it(self, t: TrackRecord) -> bool:
        """Whether a track leaving the view moved in the image mostly by the camera's motion (its
        motion against the world under ``exit_world_frac`` of its image motion)."""
        frac = self.cfg.exit_world_frac
        m = self._exit_motion(t) if frac > 0 else None
        return m is not None and m[1] < frac * m[0]

    def _left_with_world(self, t: TrackRecord, image_size: tuple[int, int]) -> bool:
        """Whether a track leaving the view held still in the world while it was seen: over its last
        second of consecutive hits its image motion was mostly the camera's, and what was left is
        slow enough to keep it within the gate for ``max_s``."""
        if not self._camera_moved_it(t):
            return False
        _, world, span = self._exit_motion(t)
        drift = world / span * self.cfg.max_s  # px it would drift through the window
        return drift <= self.cfg.max_dist * float(np.hypot(*image_size))
