import math

import cv2
import numpy as np
import pytest

from app.config_loading import validate
from app.errors import ConfigError
from perception.egomotion import EgoMotionConfig, EgoMotionEstimator
from perception.egomotion.estimator import corner_disagreement
from perception.egomotion.synthetic import textured_background, translation, view
from perception.geometry.rotations import camera_rotation, rotation_homography
from perception.types import Attitude, CameraIntrinsics, Frame

W = H = 360
INTR = CameraIntrinsics.from_hfov(W, H, 0.6)
CENTRE = translation(-W / 2, -H / 2)  # canvas (720 x 720) -> view origin


@pytest.fixture(scope="module")
def canvas():
    return textured_background(np.random.default_rng(1), 2 * W, 2 * H)


def _frame(grey, t, seq=0, intr=INTR):
    return Frame(cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR), t, seq, "rgb", intr)


def _rot(deg):
    a = math.radians(deg)
    r = np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])
    return translation(W / 2, H / 2) @ r @ translation(-W / 2, -H / 2)


def _att(t, yaw=0.0, pitch=0.0, roll=0.0):
    return Attitude(timestamp=t, roll=roll, pitch=pitch, yaw=yaw)


def test_no_telemetry_flow_recovers_known_homography(canvas):
    h_true = _rot(1.2) @ translation(6.3, -3.7)
    h_true[2, 0] = 2e-5
    est = EgoMotionEstimator(EgoMotionConfig())
    first = est.update(_frame(view(canvas, CENTRE, W, H), 0.0), None)
    assert first.source == "identity"
    h = est.update(_frame(view(canvas, h_true @ CENTRE, W, H), 1 / 30, 1), None)
    assert h.source == "flow"
    assert h.inlier_ratio > 0.8
    assert corner_disagreement(h.matrix, h_true, W, H) < 1.0


def test_nan_attitude_does_not_crash_and_falls_back_to_flow(canvas):
    h_true = translation(-4.0, 2.5)
    est = EgoMotionEstimator()
    est.update(_frame(view(canvas, CENTRE, W, H), 0.0), _att(0.0))
    bad = Attitude(timestamp=1 / 30, roll=math.nan, pitch=0.0, yaw=0.0)
    h = est.update(_frame(view(canvas, h_true @ CENTRE, W, H), 1 / 30, 1), bad)
    assert h.source == "flow"
    assert corner_disagreement(h.matrix, h_true, W, H) < 1.0
    assert "non-finite" in est.last_imu_reason
    # A broken gimbal quaternion is caught too.
    bad_q = Attitude(timestamp=2 / 30, roll=0.0, pitch=0.0, yaw=0.0, gimbal_q=(0.0, 0.0, 0.0, 0.0))
    h2 = est.update(_frame(view(canvas, h_true @ h_true @ CENTRE, W, H), 2 / 30, 2), bad_q)
    assert h2.source == "flow"


def _rotating_views(canvas, atts):
    K = INTR.K  # noqa: N806
    R0 = camera_rotation(atts[0])  # noqa: N806
    return [view(canvas, rotation_homography(K, R0, camera_rotation(a)) @ CENTRE, W, H) for a in atts]


def test_imu_and_flow_agree_on_a_camera_rotation(canvas):
    atts = [_att(0.0), _att(1 / 30, yaw=math.radians(0.7), pitch=math.radians(0.3))]
    imgs = _rotating_views(canvas, atts)
    h_true = rotation_homography(INTR.K, camera_rotation(atts[0]), camera_rotation(atts[1]))
    est = EgoMotionEstimator()
    est.update(_frame(imgs[0], 0.0), atts[0])
    h = est.update(_frame(imgs[1], 1 / 30, 1), atts[1])
    assert h.source == "imu+flow"
    assert corner_disagreement(h.matrix, h_true, W, H) < 1.0
    assert est.last_disagreement_px < 1.0


def test_flow_fixes_a_biased_imu_within_the_gate(canvas):
    # The scene moves by the IMU rotation plus a 3 px translation the IMU cannot see.
    atts = [_att(0.0), _att(1 / 30, yaw=math.radians(0.5))]
    h_imu = rotation_homography(INTR.K, camera_rotation(atts[0]), camera_rotation(atts[1]))
    h_true = translation(3.0, 0.0) @ h_imu
    est = EgoMotionEstimator()
    est.update(_frame(view(canvas, CENTRE, W, H), 0.0), atts[0])
    h = est.update(_frame(view(canvas, h_true @ CENTRE, W, H), 1 / 30, 1), atts[1])
    assert h.source == "imu+flow"
    assert corner_disagreement(h.matrix, h_true, W, H) < 1.0
    assert corner_disagreement(h_imu, h_true, W, H) > 2.5


def test_big_moving_target_covering_the_view_gates_to_imu(canvas):
    atts = [_att(0.0), _att(1 / 30, yaw=math.radians(0.6))]
    imgs = _rotating_views(canvas, atts)
    h_imu = rotation_homography(INTR.K, camera_rotation(atts[0]), camera_rotation(atts[1]))
    target = textured_background(np.random.default_rng(7), 300, 300, blur=1.5)
    prev, cur = imgs[0].copy(), imgs[1].copy()
    prev[30:330, 30:330] = target  # covers ~70 % of the view ...
    cur[30:330, 42:342] = target  # ... and moves 12 px right, against the pan
    est = EgoMotionEstimator()
    est.update(_frame(prev, 0.0), atts[0])
    h = est.update(_frame(cur, 1 / 30, 1), atts[1])
    assert est.last_disagreement_px > EgoMotionConfig().gate_px
    assert h.source == "imu"
    np.testing.assert_allclose(h.matrix, h_imu, atol=1e-9)
    # Flow alone would have followed the target.
    est_flow = EgoMotionEstimator(EgoMotionConfig(mode="flow"))
    est_flow.update(_frame(prev, 0.0), None)
    hf = est_flow.update(_frame(cur, 1 / 30, 1), None)
    assert hf.source == "flow"
    c = hf.matrix @ np.array([W / 2, H / 2, 1.0])
    np.testing.assert_allclose(c[:2] / c[2], [W / 2 + 12.0, H / 2], atol=1.0)


def test_excluding_the_target_lets_flow_see_the_background(canvas):
    h_true = translation(-5.0, 0.0)
    prev = view(canvas, CENTRE, W, H)
    cur = view(canvas, h_true @ CENTRE, W, H)
    target = textured_background(np.random.default_rng(3), 120, 120, blur=1.5)
    prev[100:220, 100:220] = target
    cur[100:220, 115:235] = target
    est = EgoMotionEstimator(EgoMotionConfig(mode="flow"))
    est.update(_frame(prev, 0.0), None)
    h = est.update(_frame(cur, 1 / 30, 1), None, exclude_boxes=[np.array([115.0, 100.0, 235.0, 220.0])])
    assert h.source == "flow" and h.inlier_ratio > 0.9
    assert corner_disagreement(h.matrix, h_true, W, H) < 1.0


def test_textureless_sky_uses_imu_and_nothing_gives_identity():
    sky = np.full((H, W), 170, np.uint8)
    atts = [_att(0.0), _att(1 / 30, yaw=math.radians(0.5))]
    h_imu = rotation_homography(INTR.K, camera_rotation(atts[0]), camera_rotation(atts[1]))
    est = EgoMotionEstimator()
    est.update(_frame(sky, 0.0), atts[0])
    h = est.update(_frame(sky, 1 / 30, 1), atts[1])
    assert h.source == "imu"
    np.testing.assert_allclose(h.matrix, h_imu)
    h2 = est.update(_frame(sky, 2 / 30, 2), None)
    assert h2.source == "identity"
    np.testing.assert_allclose(h2.matrix, np.eye(3))


def test_backwards_and_absurd_attitude_fall_back_to_flow(canvas):
    h_true = translation(2.0, 1.0)
    est = EgoMotionEstimator()
    est.update(_frame(view(canvas, CENTRE, W, H), 1.0), _att(1.0))
    h = est.update(_frame(view(canvas, h_true @ CENTRE, W, H), 1.02, 1), _att(0.5, yaw=0.01))
    assert h.source == "flow" and "backwards" in est.last_imu_reason
    # Frame clock going backwards (attitude fine) is just as suspicious.
    h = est.update(_frame(view(canvas, h_true @ h_true @ CENTRE, W, H), 0.9, 2), _att(1.04))
    assert h.source == "flow" and "frame time went backwards" in est.last_imu_reason
    est.reset()
    est.update(_frame(view(canvas, CENTRE, W, H), 2.0), _att(2.0))
    h = est.update(_frame(view(canvas, h_true @ CENTRE, W, H), 2.033, 1), _att(2.033, yaw=math.radians(90)))
    assert h.source == "flow" and "absurd" in est.last_imu_reason
    assert corner_disagreement(h.matrix, h_true, W, H) < 1.0


def test_frame_size_change_resets_instead_of_crashing(canvas):
    est = EgoMotionEstimator()
    est.update(_frame(view(canvas, CENTRE, W, H), 0.0), _att(0.0))
    small = cv2.resize(view(canvas, CENTRE, W, H), (240, 180))
    intr_small = CameraIntrinsics.from_hfov(240, 180, 0.6)
    assert not est.size_changed
    h = est.update(_frame(small, 1 / 30, 1, intr_small), _att(1 / 30))
    assert h.source == "identity" and est.size_changed
    small2 = cv2.resize(view(canvas, translation(-4.0, 0.0) @ CENTRE, W, H), (240, 180))
    h2 = est.update(_frame(small2, 2 / 30, 2, intr_small), _att(2 / 30))
    assert h2.source == "imu+flow" and not est.size_changed
    assert corner_disagreement(h2.matrix, translation(-4.0 * 240 / W, 0.0), 240, 180) < 1.0


def test_a_frame_too_thin_for_the_flow_pyramid_falls_back_to_the_imu(canvas):
    # 640x8: OpenCV's DIS sizes its pyramid from the width and asserts on such a strip.
    strip = cv2.resize(view(canvas, CENTRE, W, H), (640, 8))
    intr = CameraIntrinsics.from_hfov(640, 8, 0.6)
    est = EgoMotionEstimator()
    for i in range(3):
        h = est.update(_frame(strip, i / 30, i, intr), _att(i / 30, yaw=0.01 * i))
    assert h.source == "imu" and np.all(np.isfinite(h.matrix))
    no_imu = EgoMotionEstimator()
    for i in range(3):
        h = no_imu.update(_frame(strip, i / 30, i, intr), None)
    assert h.source == "identity"


def test_modes_select_the_cue(canvas):
    atts = [_att(0.0), _att(1 / 30, yaw=math.radians(0.5))]
    imgs = _rotating_views(canvas, atts)
    sources = {}
    for mode in ("none", "imu", "flow", "imu+flow"):
        est = EgoMotionEstimator(EgoMotionConfig(mode=mode))
        est.update(_frame(imgs[0], 0.0), atts[0])
        sources[mode] = est.update(_frame(imgs[1], 1 / 30, 1), atts[1]).source
    assert sources == {"none": "identity", "imu": "imu", "flow": "flow", "imu+flow": "imu+flow"}


def test_config_rejects_unknown_keys_and_bad_modes():
    with pytest.raises(ConfigError, match="mode"):
        validate({"mode": "gyro"}, EgoMotionConfig, "cfg.yaml")
    with pytest.raises(ConfigError, match="grid_stepp"):
        validate({"grid_stepp": 4}, EgoMotionConfig, "cfg.yaml")


def test_previous_frame_boxes_are_excluded_where_the_pan_moves_them(canvas):
    atts = [_att(0.0), _att(1 / 30, yaw=math.radians(3.0))]  # ~30 px pan
    imgs = _rotating_views(canvas, atts)
    h_imu = rotation_homography(INTR.K, camera_rotation(atts[0]), camera_rotation(atts[1]))
    prev, cur = imgs[0].copy(), imgs[1].copy()
    target = textured_background(np.random.default_rng(5), 160, 160, blur=1.5)
    prev[100:260, 100:260] = target
    p = h_imu @ np.array([180.0, 180.0, 1.0])
    cx, cy = round(p[0] / p[2]), round(p[1] / p[2])
    cur[cy - 80 + 6 : cy + 80 + 6, cx - 80 : cx + 80] = target  # the target also moves 6 px down
    est = EgoMotionEstimator(EgoMotionConfig(min_inlier_ratio=0.95))
    est.update(_frame(prev, 0.0), atts[0])
    h = est.update(_frame(cur, 1 / 30, 1), atts[1], exclude_boxes=[np.array([100.0, 100.0, 260.0, 260.0])])
    # Every sample left is background: the fit is clean and agrees with the IMU.
    assert h.source == "imu+flow" and h.inlier_ratio > 0.95
    assert corner_disagreement(h.matrix, h_imu, W, H) < 1.0


def test_sky_heavy_frame_flow_only_stays_accurate(canvas):
    # Ground only in the bottom quarter: a homography fitted there would extrapolate badly into
    # the sky where the targets are; the auto model falls back to a similarity.
    atts = [_att(0.0, pitch=math.radians(1.0)), _att(1 / 30, yaw=math.radians(0.8), pitch=math.radians(1.2))]
    imgs = _rotating_views(canvas, atts)
    h_true = rotation_homography(INTR.K, camera_rotation(atts[0]), camera_rotation(atts[1]))
    for img in imgs:
        img[: 3 * H // 4] = 200
    est = EgoMotionEstimator(EgoMotionConfig(mode="flow"))
    est.update(_frame(imgs[0], 0.0), None)
    h = est.update(_frame(imgs[1], 1 / 30, 1), None)
    assert h.source == "flow"
    assert abs(h.matrix[2, 0]) < 1e-12 and abs(h.matrix[2, 1]) < 1e-12  # similarity
    err = corner_disagreement(h.matrix, h_true, W, H)
    assert err < 3.0  # what a similarity can do against a 0.8 deg rotation's perspective terms
    forced = EgoMotionEstimator(EgoMotionConfig(mode="flow", flow_model="homography"))
    forced.update(_frame(imgs[0], 0.0), None)
    assert corner_disagreement(forced.update(_frame(imgs[1], 1 / 30, 1), None).matrix, h_true, W, H) > 2 * err


@pytest.mark.parametrize("layout", ["grey2d", "grey1", "bgra", "float"])
def test_other_image_layouts_work(canvas, layout):
    h_true = translation(3.0, -2.0)
    imgs = [view(canvas, CENTRE, W, H), view(canvas, h_true @ CENTRE, W, H)]
    conv = {
        "grey2d": lambda g: g,
        "grey1": lambda g: g[:, :, None],
        "bgra": lambda g: cv2.cvtColor(g, cv2.COLOR_GRAY2BGRA),
        "float": lambda g: cv2.cvtColor(g, cv2.COLOR_GRAY2BGR).astype(np.float32) / 255.0,
    }[layout]
    est = EgoMotionEstimator()
    est.update(Frame(conv(imgs[0]), 0.0, 0, "ir", INTR), None)
    h = est.update(Frame(conv(imgs[1]), 1 / 30, 1, "ir", INTR), None)
    assert h.source == "flow"
    assert corner_disagreement(h.matrix, h_true, W, H) < 1.0


def _gimbal_att(t, gimbal_yaw_deg, vehicle_yaw=0.0):
    from perception.geometry.rotations import gimbal_euler_to_quat

    q = gimbal_euler_to_quat(0.0, 0.0, math.radians(gimbal_yaw_deg))
    return Attitude(timestamp=t, roll=0.0, pitch=0.0, yaw=vehicle_yaw, gimbal_q=q, gimbal_frame="body")


def test_a_gimbal_step_the_flow_cannot_follow_is_taken_from_the_imu(canvas):
    # A servo mount reports its commanded angle: a 45 deg gimbal command arrives as a step between two
    # frames, and the new view shares nothing with the old one. The vehicle itself did not turn, so
    # this is no absurd attitude: the IMU homography is the only cue there is.
    atts = [_gimbal_att(0.0, 0.0), _gimbal_att(1 / 30, 45.0)]
    h_true = rotation_homography(INTR.K, camera_rotation(atts[0]), camera_rotation(atts[1]))
    other = textured_background(np.random.default_rng(7), W, H)
    est = EgoMotionEstimator()
    est.update(_frame(view(canvas, CENTRE, W, H), 0.0), atts[0])
    h = est.update(_frame(other, 1 / 30, 1), atts[1])
    assert h.source == "imu" and est.last_imu_reason == ""
    assert est.last_step_deg == pytest.approx(45.0, abs=1e-6)
    np.testing.assert_allclose(h.matrix, h_true)
    # Flow alone cannot see it; the IMU alone takes it too.
    flow_only = EgoMotionEstimator(EgoMotionConfig(mode="flow"))
    flow_only.update(_frame(view(canvas, CENTRE, W, H), 0.0), atts[0])
    h_flow = flow_only.update(_frame(other, 1 / 30, 1), atts[1])
    assert corner_disagreement(h_flow.matrix, h_true, W, H) > 100.0
    imu_only = EgoMotionEstimator(EgoMotionConfig(mode="imu"))
    imu_only.update(_frame(view(canvas, CENTRE, W, H), 0.0), atts[0])
    assert imu_only.update(_frame(other, 1 / 30, 1), atts[1]).source == "imu"


def test_a_gimbal_step_beyond_90_deg_keeps_points_behind_the_camera_behind():
    # 114 deg (T3's second step): the previous image centre is now behind the camera, w < 0.
    atts = [_gimbal_att(0.0, -15.0), _gimbal_att(1 / 30, 99.0)]
    sky = np.full((H, W), 170, np.uint8)
    est = EgoMotionEstimator()
    est.update(_frame(sky, 0.0), atts[0])
    h = est.update(_frame(sky, 1 / 30, 1), atts[1])
    assert h.source == "imu"
    centre = h.matrix @ np.array([W / 2, H / 2, 1.0])
    assert centre[2] < 0


def test_a_gimbal_step_the_frames_do_not_show_is_refuted_by_flow(canvas):
    # A broken gimbal report (a step that did not happen): the frames are continuous, 3 px apart.
    h_true = translation(3.0, -1.0)
    est = EgoMotionEstimator()
    est.update(_frame(view(canvas, CENTRE, W, H), 0.0), _gimbal_att(0.0, 0.0))
    h = est.update(_frame(view(canvas, h_true @ CENTRE, W, H), 1 / 30, 1), _gimbal_att(1 / 30, 45.0))
    assert h.source == "flow" and "refuted by flow" in est.last_imu_reason
    assert corner_disagreement(h.matrix, h_true, W, H) < 1.0


def test_the_vehicle_itself_cannot_jump_even_with_a_gimbal(canvas):
    # The vehicle's attitude jumps 60 deg in a frame while the gimbal holds still relative to it: absurd.
    h_true = translation(2.0, 0.0)
    est = EgoMotionEstimator()
    est.update(_frame(view(canvas, CENTRE, W, H), 0.0), _gimbal_att(0.0, 0.0))
    h = est.update(
        _frame(view(canvas, h_true @ CENTRE, W, H), 1 / 30, 1),
        _gimbal_att(1 / 30, 0.0, vehicle_yaw=math.radians(60.0)),
    )
    assert h.source == "flow" and "absurd rotation" in est.last_imu_reason


def _servo_slew(cfg: EgoMotionConfig) -> tuple[list, list]:
    """A servo mount reports a 36 deg gimbal step at once (a step: more than the vehicle can turn in a
    frame) and slews there at 1.5 deg a frame (45 deg/s at 30 fps; unseeded DIS follows ~2 deg a frame
    here) over wide textured ground. Returns the estimator's and the true homographies per frame."""
    K = INTR.K  # noqa: N806
    ground = textured_background(np.random.default_rng(3), 4 * W, 2 * H)
    centre = translation(-1.5 * W, -H / 2)  # the view starts in the middle of the strip
    n = 28
    reported = [_gimbal_att(k / 30, 0.0 if k == 0 else 36.0) for k in range(n)]
    actual = [camera_rotation(_gimbal_att(k / 30, min(1.5 * k, 36.0))) for k in range(n)]
    est = EgoMotionEstimator(cfg)
    got, true = [], []
    for k in range(n):
        img = view(ground, rotation_homography(K, actual[0], actual[k]) @ centre, W, H)
        h = est.update(_frame(img, k / 30, k), reported[k])
        if k:
            got.append(h.matrix)
            true.append(rotation_homography(K, actual[k - 1], actual[k]))
    return got, true


def test_a_servo_still_slewing_to_a_reported_step_is_followed_by_flow():
    # The frames of the step are continuous, so flow refutes it as a step; the camera then catches up
    # with the report over 24 frames, which flow follows, and the whole step is there at the end.
    got, true = _servo_slew(EgoMotionConfig())
    worst = max(corner_disagreement(g, t, W, H) for g, t in zip(got, true, strict=True))
    assert worst < 3.0
    total = np.linalg.multi_dot(got[::-1])
    assert corner_disagreement(total, np.linalg.multi_dot(true[::-1]), W, H) < 5.0
    # Refuted and dropped, as without the lag: the camera's slew after the report is lost.
    got0, true0 = _servo_slew(EgoMotionConfig(gimbal_settle_s=0.0))
    total0 = np.linalg.multi_dot(got0[::-1])
    assert corner_disagreement(total0, np.linalg.multi_dot(true0[::-1]), W, H) > 100.0


def test_a_reported_step_that_never_came_is_held_as_the_reports_offset():
    # The gimbal report jumps 45 deg and stays there while the camera never moves; after a third of a
    # second without catching up, the 45 deg are the report's offset, and the camera's own later turn
    # (0.5 deg a frame, reported with the offset) is followed by IMU and flow together.
    K = INTR.K  # noqa: N806
    ground = textured_background(np.random.default_rng(4), 4 * W, 2 * H)
    centre = translation(-1.5 * W, -H / 2)
    yaw = [0.0] * 21 + [0.5 * k for k in range(1, 11)]
    est = EgoMotionEstimator()
    errors, sources = [], []
    for k, y in enumerate(yaw):
        img = view(
            ground,
            rotation_homography(K, camera_rotation(_gimbal_att(0, 0.0)), camera_rotation(_gimbal_att(0, y)))
            @ centre,
            W,
            H,
        )
        h = est.update(_frame(img, k / 30, k), _gimbal_att(k / 30, y + (45.0 if k else 0.0)))
        if k:
            true = rotation_homography(
                K, camera_rotation(_gimbal_att(0, yaw[k - 1])), camera_rotation(_gimbal_att(0, y))
            )
            errors.append(corner_disagreement(h.matrix, true, W, H))
            sources.append(h.source)
    assert max(errors) < 2.0
    assert set(sources[-10:]) == {"imu+flow"}
