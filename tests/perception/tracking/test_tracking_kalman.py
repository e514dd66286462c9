import numpy as np
from filterpy.kalman import KalmanFilter

from perception.tracking.kalman import BoxKalman


def _filterpy_like(kf: BoxKalman, z0: np.ndarray) -> KalmanFilter:
    mean, cov = kf.initiate(z0[None])
    f = KalmanFilter(dim_x=8, dim_z=4)
    f.x = mean[0].copy()
    f.P = cov[0].copy()
    f.H = np.eye(4, 8)
    return f


def test_batched_filter_matches_filterpy_step_for_step():
    rng = np.random.default_rng(0)
    kf = BoxKalman()
    z0 = np.array([[100.0, 80.0, 8.0, 6.0], [30.0, 200.0, 20.0, 12.0]])
    mean, cov = kf.initiate(z0)
    refs = [_filterpy_like(kf, z) for z in z0]
    dt = 1 / 15
    for step in range(12):
        mean, cov = kf.predict(mean, cov, dt)
        q = kf.process_noise(np.stack([r.x for r in refs]), dt)
        for i, r in enumerate(refs):
            r.F = kf.transition(dt)
            r.predict(Q=q[i])
        np.testing.assert_allclose(mean, np.stack([r.x for r in refs]), rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(cov, np.stack([r.P for r in refs]), rtol=1e-9, atol=1e-9)
        z = z0 + np.array([[30.0, -10.0, 0, 0]]) * dt * (step + 1) + rng.normal(0, 0.3, z0.shape)
        mean, cov = kf.update(mean, cov, z)
        rr = kf.measurement_noise(z)
        for i, r in enumerate(refs):
            r.update(z[i], R=rr[i])
        np.testing.assert_allclose(mean, np.stack([r.x for r in refs]), rtol=1e-7, atol=1e-7)
        np.testing.assert_allclose(cov, np.stack([r.P for r in refs]), rtol=1e-7, atol=1e-7)
    # The filter has learned the constant velocity (px/s).
    np.testing.assert_allclose(mean[:, 4:6], [[30.0, -10.0]] * 2, atol=5.0)


def _apply(H, p):  # noqa: N803
    q = H @ np.array([p[0], p[1], 1.0])
    return q[:2] / q[2]


def test_warp_moves_mean_exactly_and_uses_the_jacobian():
    kf = BoxKalman()
    mean, cov = kf.initiate(np.array([[120.0, 90.0, 10.0, 8.0]]))
    mean[0, 4:6] = [20.0, -5.0]
    a = np.deg2rad(3.0)
    c, s = 1.05 * np.cos(a), np.sin(a)
    H = np.array([[c, -s, 7.0], [s, c, -3.0], [1e-4, 2e-5, 1.0]])  # noqa: N806
    wm, wc = kf.warp(mean, cov, H)
    np.testing.assert_allclose(wm[0, :2], _apply(H, mean[0, :2]), atol=1e-9)
    # Numeric Jacobian at the centre.
    eps = 1e-4
    c = mean[0, :2]
    J = np.stack([(_apply(H, c + e) - _apply(H, c - e)) / (2 * eps) for e in np.eye(2) * eps], axis=1)  # noqa: N806
    np.testing.assert_allclose(wm[0, 4:6], J @ mean[0, 4:6], rtol=1e-6)
    np.testing.assert_allclose(wc[0, :2, :2], J @ cov[0, :2, :2] @ J.T, rtol=1e-6)
    # Sizes scale with the local stretch (about 1.05 here).
    assert 1.0 < wm[0, 2] / mean[0, 2] < 1.1 and 1.0 < wm[0, 3] / mean[0, 3] < 1.1
    # Covariance stays symmetric positive definite.
    np.testing.assert_allclose(wc[0], wc[0].T, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(wc[0]) > 0)


def test_identity_warp_is_a_no_op():
    kf = BoxKalman()
    mean, cov = kf.initiate(np.array([[1.0, 2.0, 3.0, 4.0]]))
    wm, wc = kf.warp(mean, cov, np.eye(3))
    np.testing.assert_array_equal(wm, mean)
    np.testing.assert_array_equal(wc, cov)
