"""Constant-velocity Kalman filter over boxes, batched over all tracks.

State per track: ``(cx, cy, w, h, vcx, vcy, vw, vh)`` with velocities in px/s; measurement
``(cx, cy, w, h)``. The equations are the linear Kalman filter of filterpy
(``filterpy.kalman.KalmanFilter``; a test checks they agree step for step) but evaluated for every
track at once with numpy, since a per-object filterpy filter costs ~40 us per predict+update, which
alone would eat the tracker's 2 ms budget at 50 targets. Noise follows ByteTrack/BoT-SORT: standard
deviations proportional to the box size, with a floor so that tiny boxes do not get near-zero noise.
"""

from __future__ import annotations

import numpy as np

NDIM = 4


class BoxKalman:
    """Noise model and batched predict / update / homography warp."""

    def __init__(
        self,
        std_weight_position: float = 1.0 / 20.0,
        std_weight_velocity: float = 1.0 / 160.0,
        nominal_fps: float = 30.0,
        min_size_px: float = 4.0,
    ) -> None:
        self.wp = std_weight_position
        self.wv = std_weight_velocity
        self.fps = nominal_fps
        self.min_size = min_size_px
        self._H = np.eye(NDIM, 2 * NDIM)

    def _scale(self, wh: np.ndarray) -> np.ndarray:
        """(N, 4) per-component size scale [w, h, w, h], floored."""
        s = np.maximum(wh, self.min_size)
        return np.concatenate([s, s], axis=1)

    def transition(self, dt: float) -> np.ndarray:
        """State transition matrix F for a time step ``dt`` (s)."""
        F = np.eye(2 * NDIM)  # noqa: N806
        F[:NDIM, NDIM:] = dt * np.eye(NDIM)
        return F

    def process_noise(self, mean: np.ndarray, dt: float) -> np.ndarray:
        """(N, 8, 8) diagonal Q; variances grow linearly with dt (in nominal frames)."""
        s = self._scale(mean[:, 2:4])
        r = max(dt * self.fps, 1e-3)
        std = np.concatenate([self.wp * s, self.wv * self.fps * s], axis=1)
        q = np.zeros((len(mean), 2 * NDIM, 2 * NDIM))
        idx = np.arange(2 * NDIM)
        q[:, idx, idx] = std**2 * r
        return q

    def measurement_noise(self, z: np.ndarray) -> np.ndarray:
        """(N, 4, 4) diagonal R from the measured box sizes."""
        s = self._scale(z[:, 2:4])
        r = np.zeros((len(z), NDIM, NDIM))
        idx = np.arange(NDIM)
        r[:, idx, idx] = (self.wp * s) ** 2
        return r

    def initiate(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """New tracks from (N, 4) measurements: zero velocity, wide velocity prior."""
        z = np.asarray(z, dtype=float).reshape(-1, NDIM)
        mean = np.concatenate([z, np.zeros_like(z)], axis=1)
        s = self._scale(z[:, 2:4])
        std = np.concatenate([2 * self.wp * s, 10 * self.wv * self.fps * s], axis=1)
        cov = np.zeros((len(z), 2 * NDIM, 2 * NDIM))
        idx = np.arange(2 * NDIM)
        cov[:, idx, idx] = std**2
        return mean, cov

    def predict(self, mean: np.ndarray, cov: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """x = F x, P = F P F^T + Q for every track."""
        if len(mean) == 0:
            return mean, cov
        F = self.transition(dt)  # noqa: N806
        q = self.process_noise(mean, dt)
        mean = mean @ F.T
        cov = F @ cov @ F.T + q
        return mean, cov

    def update(self, mean: np.ndarray, cov: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Measurement update of (N, 8) means with (N, 4) boxes (Joseph form, like filterpy)."""
        if len(mean) == 0:
            return mean, cov
        r = self.measurement_noise(z)
        Hm = self._H  # noqa: N806
        S = Hm @ cov @ Hm.T + r  # noqa: N806
        PHt = cov @ Hm.T  # noqa: N806
        K = np.linalg.solve(S, PHt.transpose(0, 2, 1)).transpose(0, 2, 1)  # noqa: N806
        y = z - mean @ Hm.T
        mean = mean + np.einsum("nij,nj->ni", K, y)
        ikh = np.eye(2 * NDIM) - K @ Hm
        cov = ikh @ cov @ ikh.transpose(0, 2, 1) + K @ r @ K.transpose(0, 2, 1)
        return mean, cov

    @staticmethod
    def warp(mean: np.ndarray, cov: np.ndarray, H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # noqa: N803
        """Move states from the previous image into the current one through homography ``H``.

        The centre is mapped exactly; velocity and covariance go through the Jacobian J of H at
        the centre, and the sizes scale by the norms of J's columns (rotation-free stretch).
        """
        if len(mean) == 0 or np.allclose(H, np.eye(3)):
            return mean, cov
        c = mean[:, :2]
        u = c @ H[0, :2] + H[0, 2]
        v = c @ H[1, :2] + H[1, 2]
        w = c @ H[2, :2] + H[2, 2]
        w = np.where(np.abs(w) < 1e-9, 1e-9, w)
        uv = np.stack([u, v], axis=1)
        # d(uv/w)/dc = (H[:2,:2] w - uv H[2,:2]^T) / w^2
        J = (H[None, :2, :2] * w[:, None, None] - uv[:, :, None] * H[None, 2, None, :2]) / (  # noqa: N806
            w[:, None, None] ** 2
        )
        sx = np.linalg.norm(J[:, :, 0], axis=1)
        sy = np.linalg.norm(J[:, :, 1], axis=1)
        n = len(mean)
        A = np.zeros((n, 2 * NDIM, 2 * NDIM))  # noqa: N806
        A[:, 0:2, 0:2] = J
        A[:, 4:6, 4:6] = J
        A[:, 2, 2] = A[:, 6, 6] = sx
        A[:, 3, 3] = A[:, 7, 7] = sy
        new_mean = np.einsum("nij,nj->ni", A, mean)
        new_mean[:, 0] = u / w
        new_mean[:, 1] = v / w
        new_cov = A @ cov @ A.transpose(0, 2, 1)
        return new_mean, new_cov
