"""Background motion in the rendered images follows the telemetry rotation homography."""

from __future__ import annotations

import cv2
import numpy as np

from perception.geometry.rotations import camera_rotation, rotation_homography
from sim_fixtures.scenario import get_scenario
from sim_fixtures.sensor import Degradations

CLEAN = Degradations(noise_sigma=0.0, thermal_noise=0.0, thermal_fpn=0.0)

# Pixel-corner coordinates (homography convention) <-> pixel-index coordinates (cv2.warpPerspective).
_T = np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 0.5], [0.0, 0.0, 1.0]])


def _index_homography(H: np.ndarray) -> np.ndarray:  # noqa: N803
    return np.linalg.inv(_T) @ H @ _T


def _mask_targets(shape, gts, pad=6):
    m = np.ones(shape[:2], bool)
    for g in gts:
        x1, y1, x2, y2 = (int(v) for v in g.box)
        m[max(0, y1 - pad) : y2 + pad, max(0, x1 - pad) : x2 + pad] = False
    return m


def test_rendered_background_moves_by_telemetry_homography():
    sc = get_scenario("M1", seed=3, width=200, height=160, hfov=0.6, duration_s=4.0, degradations=CLEAN)
    K = sc.intrinsics.K
    checked = 0
    # The three frame pairs (k, k+4) with the most rotation in the first 4 s.
    moves = [(np.abs(sc.homography(k / 30, (k + 4) / 30)[:2, 2]).max(), k) for k in range(0, 110, 3)]
    for _, k in sorted(moves)[-3:]:
        f0 = sc.render_frame(k)
        f1 = sc.render_frame(k + 4)
        R0 = camera_rotation(sc.attitude_at(f0.timestamp))
        R1 = camera_rotation(sc.attitude_at(f1.timestamp))
        H = rotation_homography(K, R0, R1)
        # The frame attitude is the telemetry attitude at the same instant.
        assert np.allclose(camera_rotation(f0.attitude), R0)
        warped = cv2.warpPerspective(
            f0.images["rgb"],
            _index_homography(H),
            (200, 160),
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=(0, 0, 0),
        )
        valid = (
            cv2.warpPerspective(
                np.ones((160, 200), np.uint8), _index_homography(H), (200, 160), flags=cv2.INTER_NEAREST
            )
            > 0
        )
        valid = cv2.erode(valid.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
        valid &= _mask_targets(f0.images["rgb"].shape, f0.gt + f1.gt)
        # Sky/cloud pixels (rays above the horizon with a margin) in frame k+1.
        cam1 = sc.camera_at(f1.timestamp)
        rays = sc.spec.scene.background.rays(K, 200, 160) @ cam1.R_ned_from_cam.T
        sky = (rays[:, 2] < -0.01).reshape(160, 200)
        ground = (rays[:, 2] > 0.01).reshape(160, 200)
        cur = f1.images["rgb"].astype(np.float32)
        diff_h = np.abs(warped.astype(np.float32) - cur).mean(2)
        diff_id = np.abs(f0.images["rgb"].astype(np.float32) - cur).mean(2)
        assert (valid & sky).sum() > 2000
        err_h = float(diff_h[valid & sky].mean())
        err_id = float(diff_id[valid & sky].mean())
        if (valid & ground).sum() > 500:
            # Ground texture is finer, so resampling differs more, but it still follows H much better.
            assert diff_h[valid & ground].mean() < min(1.5, 0.65 * diff_id[valid & ground].mean())
        shift = np.linalg.norm((H @ [100, 80, 1])[:2] / (H @ [100, 80, 1])[2] - [100, 80])
        assert shift > 1.5, "the camera must actually rotate between these frames"
        assert err_h < 1.0, (k, err_h)
        assert err_h < 0.5 * err_id, (k, err_h, err_id)
        checked += 1
    assert checked == 3


def test_projected_far_point_follows_homography():
    sc = get_scenario("M2", seed=1, width=320, height=240, hfov=0.6, duration_s=3.0)
    K = sc.intrinsics.K
    for t0, t1 in ((0.5, 0.5 + 1 / 30), (1.0, 1.2), (2.0, 2.5)):
        c0, c1 = sc.camera_at(t0), sc.camera_at(t1)
        # A far point in front of the camera at t0 (10 km: parallax negligible for a hovering platform).
        X = c0.C + 1e4 * (c0.R_ned_from_cam @ np.array([0.1, -0.05, 1.0]))
        uv0, _ = c0.project(X[None])
        uv1, _ = c1.project(X[None])
        H = rotation_homography(K, camera_rotation(sc.attitude_at(t0)), camera_rotation(sc.attitude_at(t1)))
        p = H @ np.array([uv0[0, 0], uv0[0, 1], 1.0])
        assert np.allclose(p[:2] / p[2], uv1[0], atol=1e-3)


def test_telemetry_rate_and_agreement_with_frames():
    sc = get_scenario("M4", seed=0, width=64, height=64, duration_s=2.0)
    tel = sc.telemetry(50.0)
    assert len(tel) == 101
    ts = np.array([a.timestamp for a, _ in tel])
    assert np.allclose(np.diff(ts), 0.02)
    f = sc.render_frame(15, ())
    a = sc.attitude_at(0.5)
    assert f.timestamp == 0.5
    assert (f.attitude.roll, f.attitude.pitch, f.attitude.yaw, f.attitude.gimbal_q) == (
        a.roll,
        a.pitch,
        a.yaw,
        a.gimbal_q,
    )
    # The follow platform moves: velocity agrees with the position change.
    p0, p1 = sc.position_at(1.0), sc.position_at(1.1)
    dn = (p1.lat_deg - p0.lat_deg) * np.pi / 180 * 6378137.0
    assert abs(dn / 0.1 - (p0.vn + p1.vn) / 2) < 0.3
    assert np.hypot(p0.vn, p0.ve) > 2.0


def test_rolling_shutter_rows_see_their_own_read_out_time():
    ro = 0.08
    gs = get_scenario("M1", seed=3, width=200, height=160, duration_s=3.0, degradations=CLEAN)
    rs = get_scenario(
        "M1",
        seed=3,
        width=200,
        height=160,
        duration_s=3.0,
        degradations=Degradations(noise_sigma=0.0, rolling_shutter_s=ro),
    )
    # The frame with the fastest rotation in the first 2.5 s.
    k = max(range(0, 75, 2), key=lambda i: np.abs(gs.homography(i / 30 - 0.01, i / 30 + 0.01)[:2, 2]).max())
    t = k / gs.fps
    img_rs = rs.render_frame(k).images["rgb"].astype(np.float32)
    img_gs = gs.render_frame(k).images["rgb"].astype(np.float32)
    # The middle row is read at t.
    assert np.abs(img_rs[78:82] - img_gs[78:82]).mean() < 0.5
    # Rows near the top/bottom are read about ro/2 earlier/later: they match a frame rendered then.
    for rows in (slice(3, 9), slice(151, 157)):
        y = (rows.start + rows.stop) / 2
        cam_then = gs.camera_at(t + (y / 160 - 0.5) * ro)
        then = gs.spec.scene.render(cam_then, t, k)[0][..., :3].astype(np.float32)
        a, b, c = img_rs[rows, 10:-10], img_gs[rows, 10:-10], then[rows, 10:-10]
        assert np.abs(a - b).mean() > 0.3  # visibly different from the global-shutter frame
        assert np.abs(a - c).mean() < 0.5 * np.abs(a - b).mean()
