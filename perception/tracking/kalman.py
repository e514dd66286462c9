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
_EYE3 = np.eye(3)
_SIZE_IDX = np.array([2, 3, 6, 7])  # w, h and their velocities in the state
_SIZE_COLS8 = np.array([2, 3] * 4)  # w, h of the state, once per block of the noise diagonal
_DT_FLAT = np.arange(NDIM) * (2 * NDIM + 1) + NDIM  # F[i, i + 4] in the flattened 8x8 F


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
        self._f = np.eye(2 * NDIM)  # F of the last predict: only its dt entries change
        # Per state component: the size it scales with ([w, h] four times) and its noise weight.
        self._q_weight = np.array([self.wp] * 4 + [self.wv * self.fps] * 4)

    def _scale(self, wh: np.ndarray) -> np.ndarray:
        """(N, 4) per-component size scale [w, h, w, h], floored."""
        s = np.maximum(wh, self.min_size)
        return np.concatenate([s, s], axis=1)

    def transition(self, dt: float) -> np.ndarray:
        """State transition matrix F for a time step ``dt`` (s)."""
        F = np.eye(2 * NDIM)  # noqa: N806
        idx = np.arange(NDIM)
        F[idx, idx + NDIM] = dt
        return F

    def process_noise_diag(self, mean: np.ndarray, dt: float) -> np.ndarray:
        """(N, 8) variances of the diagonal Q; they grow linearly with dt (in nominal frames)."""
        r = max(dt * self.fps, 1e-3)
        # One gather of [w, h] four times and one weight row: the products of the per-block form.
        q = np.maximum(mean[:, _SIZE_COLS8], self.min_size)
        q *= self._q_weight
        np.square(q, out=q)
        q *= r
        return q

    def process_noise(self, mean: np.ndarray, dt: float) -> np.ndarray:
        """(N, 8, 8) diagonal Q."""
        q = np.zeros((len(mean), 2 * NDIM, 2 * NDIM))
        idx = np.arange(2 * NDIM)
        q[:, idx, idx] = self.process_noise_diag(mean, dt)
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
        F = self._f  # noqa: N806
        F.ravel()[_DT_FLAT] = dt  # the frame interval varies in its last bits: set, not rebuilt
        q = self.process_noise_diag(mean, dt)
        mean = mean @ F.T
        cov = F @ cov @ F.T
        _diagonal(cov)[:] += q
        return mean, cov

    def update(self, mean: np.ndarray, cov: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Measurement update of (N, 8) means with (N, 4) boxes.

        The measurement matrix is [I 0], so H P H^T and P H^T are slices of P; the covariance
        update is the (I - K H) P form, equal to filterpy's Joseph form for the optimal gain.
        """
        if len(mean) == 0:
            return mean, cov
        r = np.maximum(z[:, _SIZE_COLS8[:NDIM]], self.min_size)  # R's diagonal: [w, h, w, h] ...
        r *= self.wp
        np.square(r, out=r)  # ... as (wp * size)^2
        S = cov[:, :NDIM, :NDIM].copy()  # noqa: N806
        _diagonal(S)[:] += r
        K = cov[:, :, :NDIM] @ _inv_spd4(S)  # noqa: N806  (P H^T S^-1)
        y = z - mean[:, :NDIM]
        mean = mean + (K @ y[:, :, None])[:, :, 0]
        new_cov = K @ cov[:, :NDIM, :]
        np.subtract(cov, new_cov, out=new_cov)
        # Symmetrise: the short form drifts by rounding otherwise.
        sym = new_cov + new_cov.transpose(0, 2, 1)
        sym *= 0.5
        return mean, sym

    @staticmethod
    def warp(mean: np.ndarray, cov: np.ndarray, H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # noqa: N803
        """Move states from the previous image into the current one through homography ``H``.

        The centre is mapped exactly; velocity and covariance go through the Jacobian J of H at
        the centre, and the sizes scale by the norms of J's columns (rotation-free stretch).
        """
        if len(mean) == 0 or not np.count_nonzero(H != _EYE3):
            return mean, cov
        c = mean[:, :2]
        uvw = c @ H[:, :2].T + H[:, 2]  # (N, 3)
        w = uvw[:, 2:3]
        w = np.where(np.abs(w) < 1e-9, 1e-9, w)
        uv = uvw[:, :2]
        # d(uv/w)/dc = (H[:2,:2] w - uv H[2,:2]^T) / w^2
        J = (H[None, :2, :2] * w[:, :, None] - uv[:, :, None] * H[None, 2:3, :2]) / (w[:, :, None] ** 2)  # noqa: N806
        sxy = np.sqrt((J * J).sum(axis=1))  # column norms: (N, 2) stretch of w and h
        n = len(mean)
        A = np.zeros((n, 2 * NDIM, 2 * NDIM))  # noqa: N806
        A[:, 0:2, 0:2] = J
        A[:, 4:6, 4:6] = J
        A[:, _SIZE_IDX, _SIZE_IDX] = np.concatenate([sxy, sxy], axis=1)
        new_mean = (A @ mean[:, :, None])[:, :, 0]
        new_mean[:, :2] = uv / w
        new_cov = A @ cov @ A.transpose(0, 2, 1)
        return new_mean, new_cov


def _diagonal(a: np.ndarray) -> np.ndarray:
    """Writable view of the diagonals of a C-contiguous (N, k, k) stack (faster than fancy indexing)."""
    n, k, _ = a.shape
    if not a.flags.c_contiguous:
        raise ValueError("_diagonal needs a C-contiguous stack")
    return a.reshape(n, k * k)[:, :: k + 1]


def _inv_spd4(S: np.ndarray) -> np.ndarray:  # noqa: N803
    """Inverse of a batch of symmetric positive-definite 4x4 matrices via 2x2 blocks.

    Closed form (Schur complement) is several times faster than ``np.linalg.inv`` on small
    batches, where LAPACK's per-matrix call overhead dominates. Without a camera warp (and under
    the warp's block-diagonal Jacobian) the centre block never couples with the size block, and the
    inverse is that of the two diagonal blocks: the general form's own result, in half the calls.
    """
    b = S[:, :2, 2:]
    if not np.count_nonzero(b):
        return _inv_block_diagonal(S)
    a, d = S[:, :2, :2], S[:, 2:, 2:]
    out = np.zeros(S.shape)
    ai = _inv2(a)
    ai_b = ai @ b
    schur = d - b.transpose(0, 2, 1) @ ai_b
    si = _inv2(schur)
    top_right = -ai_b @ si
    out[:, :2, :2] = ai - top_right @ ai_b.transpose(0, 2, 1)
    out[:, :2, 2:] = top_right
    out[:, 2:, :2] = top_right.transpose(0, 2, 1)
    out[:, 2:, 2:] = si
    return out


_ADJUGATE_SIGN = np.array([[1.0, -1.0], [-1.0, 1.0]])
# Entries a, b, c, d of the centre and the size 2x2 block of a flattened 4x4, pairwise: the rows
# of the (8, N) gather below, and where each block's inverse goes.
_BLOCK_ENTRIES = np.array([0, 10, 1, 11, 4, 14, 5, 15])


def _inv_block_diagonal(S: np.ndarray) -> np.ndarray:  # noqa: N803
    """:func:`_inv2` of the centre and the size block of (N, 4, 4) ``S`` (off-diagonal blocks 0):
    the same products and quotients, on contiguous (2, N) rows of one gather (numpy's per-call cost
    is lowest on contiguous operands)."""
    n = len(S)
    g = S.reshape(n, 16).T[_BLOCK_ENTRIES]
    a, b, c, d = g[0:2], g[2:4], g[4:6], g[6:8]
    det = a * d
    det -= b * c
    inv = np.empty((8, n))  # [d, -b, -c, a] / det, the adjugate over the determinant
    np.divide(d, det, out=inv[0:2])
    np.negative(b, out=inv[2:4])
    np.divide(inv[2:4], det, out=inv[2:4])
    np.negative(c, out=inv[4:6])
    np.divide(inv[4:6], det, out=inv[4:6])
    np.divide(a, det, out=inv[6:8])
    out = np.zeros((n, 16))
    out[:, _BLOCK_ENTRIES] = inv.T
    return out.reshape(n, 4, 4)


def _inv2(m: np.ndarray) -> np.ndarray:
    """Batched closed-form 2x2 inverse: [[d, -b], [-c, a]] / (ad - bc)."""
    det = m[:, 0, 0] * m[:, 1, 1] - m[:, 0, 1] * m[:, 1, 0]
    return m[:, ::-1, ::-1].transpose(0, 2, 1) * _ADJUGATE_SIGN / det[:, None, None]
