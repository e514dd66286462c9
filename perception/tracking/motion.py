"""Camera motion handed to the tracker: a transformation from last frame's image into this one's.

In the style of norfair's ``CoordinatesTransformation`` (``norfair/camera_motion.py``): the tracker
is given an object that moves points and Kalman states between the previous and the current image,
and does not know whether the IMU, optical flow, both or nothing produced it. ``None`` stands for a
camera that held still. :func:`from_homography` builds one from a frame's
:class:`perception.types.Homography`, and returns ``None`` for a matrix that moves no pixel of the
frame by more than ``identity_px``: applying flow noise to a static camera only blurs its tracks.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from perception.tracking.kalman import BoxKalman
from perception.tracking.state import TrackRecord
from perception.types import Homography, TrackState

_COV_CAP = 1e8  # px^2: largest Kalman covariance entry kept (a 10^4 px sigma)
_EYE3 = np.eye(3)
_EYE3_FLAT = _EYE3.ravel().tolist()


class CoordinatesTransformation(Protocol):
    """Moves image coordinates of the previous frame into the current frame."""

    matrix: np.ndarray  # the 3x3 homography (homogeneous points: ``matrix @ [x, y, 1]``)

    def warp_states(self, means: np.ndarray, covs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 8) Kalman means and (N, 8, 8) covariances in the current image."""
        ...

    def warp_points(self, points: np.ndarray) -> np.ndarray:
        """(N, 2) image points in the current image (unchanged where they map to infinity)."""
        ...

    def warp_rays(self, rays: np.ndarray) -> np.ndarray:
        """(N, 3) homogeneous points in the current image, never divided through."""
        ...


class HomographyTransformation:
    """A frame homography as a :class:`CoordinatesTransformation`."""

    def __init__(self, matrix: np.ndarray) -> None:
        self.matrix = np.asarray(matrix, dtype=float)
        self.rows: list[list[float]] = self.matrix.tolist()

    def warp_states(self, means: np.ndarray, covs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The centre moves exactly; velocities and covariances go through the Jacobian at the
        centre (:meth:`BoxKalman.warp`), with covariances capped far beyond any gate: an exit point
        turning towards 90 deg off the axis has a near-singular warp that would otherwise overflow."""
        means, covs = BoxKalman.warp(means, covs, self.matrix)
        if len(covs):
            peak = np.abs(covs).max(axis=(1, 2))
            big = peak > _COV_CAP
            if np.count_nonzero(big):
                covs[big] *= (_COV_CAP / peak[big])[:, None, None]
        return means, covs

    def warp_points(self, points: np.ndarray) -> np.ndarray:
        """See :class:`CoordinatesTransformation`."""
        pts = np.array(points, dtype=float).reshape(-1, 2)
        uvw = pts @ self.matrix[:, :2].T + self.matrix[:, 2]
        ok = np.abs(uvw[:, 2]) > 1e-9
        if np.count_nonzero(ok) == len(pts):  # the usual case: no point at infinity to keep
            return uvw[:, :2] / uvw[:, 2:3]
        pts[ok] = uvw[ok, :2] / uvw[ok, 2:3]
        return pts

    def warp_rays(self, rays: np.ndarray) -> np.ndarray:
        """See :class:`CoordinatesTransformation`."""
        return np.asarray(rays, dtype=float).reshape(-1, 3) @ self.matrix.T

    def centre_shift(self, image_size: tuple[int, int]) -> float:
        """How far the image centre moves, in px (inf: it turns behind the camera)."""
        w, h = image_size
        c = self.matrix @ np.array([w / 2, h / 2, 1.0])
        if c[2] <= 1e-9:
            return float("inf")
        return float(np.hypot(c[0] / c[2] - w / 2, c[1] / c[2] - h / 2))


def max_corner_shift(matrix: np.ndarray, image_size: tuple[int, int]) -> float:
    """Largest displacement, in px, of the frame's corners and centre under ``matrix``."""
    w, h = image_size
    pts = np.array([[0, 0, 1], [w, 0, 1], [0, h, 1], [w, h, 1], [w / 2, h / 2, 1]], dtype=float)
    uvw = pts @ matrix.T
    if np.any(uvw[:, 2] <= 1e-9):
        return float("inf")
    return float(np.hypot(*(uvw[:, :2] / uvw[:, 2:3] - pts[:, :2]).T).max())


def from_homography(
    H: Homography | None,  # noqa: N803
    image_size: tuple[int, int] | None = None,
    identity_px: float = 0.0,
) -> HomographyTransformation | None:
    """The transformation of a frame's homography; None for no motion: no homography, a non-finite
    one, the identity, or (with ``identity_px`` > 0 and a known frame size) one that moves no corner
    of the frame by more than ``identity_px``."""
    if H is None or H.matrix is None:
        return None
    m = np.asarray(H.matrix, dtype=float)
    if m.shape != (3, 3):
        return None
    flat = m.ravel().tolist()  # nine plain floats test faster than three numpy reductions
    if flat == _EYE3_FLAT or not all(map(math.isfinite, flat)):
        return None
    if identity_px > 0 and image_size is not None and max_corner_shift(m, image_size) <= identity_px:
        return None
    return HomographyTransformation(m)


class CameraMotionChange:
    """How much the image motion the camera causes changed since the last frame, point by point.

    The warp predicts every track as fixed in the world (its Kalman velocity is its motion against
    the world). A target the camera follows keeps its place in the image instead; while the camera's
    motion is steady its Kalman velocity cancels the camera's and the warped prediction is right for
    it too, but when the camera's motion changes (a pan that starts, stops or turns sharply) the
    warped prediction of such a target is off by exactly that change. Shifting the warped
    prediction back by the change gives the prediction of a target that kept its image motion.
    """

    def __init__(self) -> None:
        self._prev: CoordinatesTransformation | None = None  # last frame's motion (None: none)

    def reset(self) -> None:
        """Forget the previous frame's motion."""
        self._prev = None

    @property
    def still(self) -> bool:
        """The last frame had no camera motion."""
        return self._prev is None

    def step(
        self, points: np.ndarray, motion: CoordinatesTransformation | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(N, 2) change, in px, of the camera-induced displacement of ``points`` (previous image)
        between the last frame and this one, and (N, 2) this frame's displacement (``motion``: this
        frame's, None for none); remembers this frame's motion for the next call."""
        prev, self._prev = self._prev, motion
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if motion is None and prev is None:
            return np.zeros_like(pts), np.zeros_like(pts)
        disp = _displacement(motion, pts)
        return disp - _displacement(prev, pts), disp


def _displacement(motion: CoordinatesTransformation | None, points: np.ndarray) -> np.ndarray:
    """(N, 2) how far ``motion`` moves each point (zero for no motion or a point sent to infinity,
    which ``warp_points`` leaves in place)."""
    if motion is None:
        return np.zeros_like(points)
    return motion.warp_points(points) - points


class FollowHypothesis:
    """The follow hypothesis of each track (``tracker.motion.follow_hypothesis``).

    Beside its warped prediction, a track in view is priced where it would be had it kept its image
    motion: the warped box moved back by the change of the camera-induced motion at it
    (:class:`CameraMotionChange`), or by all of this frame's camera motion while its velocity is
    still the filter's prior (``TrackRecord.at_rest``: a newborn, or one restarted at rest, is as
    likely still in the image as in the world). Only where that exceeds ``min_px``: a steady pan,
    hover jitter or no motion adds nothing. Tracks out of view are sought at the re-entry cues.
    """

    def __init__(self, enabled: bool, min_px: float) -> None:
        self.enabled, self.min_px = enabled, min_px
        self._change = CameraMotionChange()
        self._pending: tuple[np.ndarray, np.ndarray] | None = None  # measured before the warp
        self._step: tuple[np.ndarray, np.ndarray] | None = None  # this frame's shift, px and px/s

    def reset(self) -> None:
        """Forget the previous frame's motion."""
        self._change.reset()
        self._pending = self._step = None

    def observe(self, centres: np.ndarray, motion: CoordinatesTransformation | None, jump: bool) -> None:
        """Before the warp: the change of the camera motion at the tracks' ``centres`` (N, 2) of the
        previous image. A jump of the view restarts it (the view after a jump is a fresh start)."""
        self._pending = self._step = None
        if not self.enabled:
            return
        if jump:
            self._change.reset()
            return
        if motion is None and self._change.still:  # a camera held still: nothing to measure
            return
        self._pending = self._change.step(centres, motion)

    def boxes(self, world: np.ndarray, tracks: list[TrackRecord], dt: float) -> np.ndarray | None:
        """(N, 4) xyxy follow boxes of the warped boxes ``world`` (row-aligned with ``tracks``), or
        None where no track's differs."""
        if self._pending is None or not len(world):
            return None
        change, whole = self._pending
        big_change = np.hypot(change[:, 0], change[:, 1]) > self.min_px
        big_whole = np.hypot(whole[:, 0], whole[:, 1]) > self.min_px
        if not (np.count_nonzero(big_change) or np.count_nonzero(big_whole)):  # the usual frame
            return None
        rest = np.array([t.at_rest for t in tracks], dtype=bool)
        gone = np.array(
            [t.state is TrackState.LOST and t.exit.point is not None and not t.exit.in_view for t in tracks],
            dtype=bool,
        )
        shift = np.where(rest[:, None], whole, change)
        big = np.where(rest, big_whole, big_change) & ~gone
        if not np.count_nonzero(big):
            return None
        shift = np.where(big[:, None], shift, 0.0)
        self._step = (shift, shift / max(dt, 1e-6))
        return world - np.concatenate([shift, shift], axis=1)

    def move_matched(self, means: np.ndarray, rows: list[int]) -> None:
        """Move the Kalman means of the ``rows`` matched on their follow box onto it: the target
        kept its image motion, so its motion against the world changed by the camera's."""
        if self._step is None or not rows:
            return
        means[rows, :2] -= self._step[0][rows]
        means[rows, 4:6] -= self._step[1][rows]
