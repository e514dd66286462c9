import math

import numpy as np
import pytest

from app.config_loading import validate
from app.errors import ConfigError
from perception.geometry import GeometryConfig, TargetGeometry
from perception.geometry.rotations import camera_rotation, euler_to_matrix, gimbal_euler_to_quat
from perception.geometry.target import EARTH_RADIUS_M
from perception.tracking.synthetic import ned_direction, project_direction
from perception.types import Attitude, CameraIntrinsics, Frame, Track, TrackState, VehiclePosition

W, H = 360, 360
INTR = CameraIntrinsics.from_hfov(W, H, 0.6)
FRAME = Frame(np.zeros((H, W, 3), np.uint8), 0.0, 0, "rgb", INTR)


def _track(cx, cy, w=8.0, h=None, label="unknown"):
    h = w if h is None else h
    return Track(
        1, np.array([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2]), 0.9, TrackState.CONFIRMED, label=label
    )


def test_principal_point_is_straight_ahead():
    att = Attitude(0.0, roll=0.0, pitch=0.0, yaw=math.radians(30.0))
    t = TargetGeometry().annotate(_track(INTR.cx, INTR.cy), FRAME, att, None)
    b = t.bearing
    assert b.az_cam == pytest.approx(0.0, abs=1e-12) and b.el_cam == pytest.approx(0.0, abs=1e-12)
    assert b.az_body == pytest.approx(0.0, abs=1e-12) and b.el_body == pytest.approx(0.0, abs=1e-12)
    assert b.az_ned == pytest.approx(math.radians(30.0)) and b.el_ned == pytest.approx(0.0, abs=1e-12)


def test_camera_bearing_signs_right_and_up_are_positive():
    t = TargetGeometry().annotate(_track(INTR.cx + 100, INTR.cy - 50), FRAME, None, None)
    assert t.bearing.az_cam == pytest.approx(math.atan(100 / INTR.fx))
    assert t.bearing.el_cam > 0
    # No attitude: no NED bearing, body assumes a forward-fixed camera.
    assert t.bearing.az_ned is None and t.bearing.el_ned is None
    assert t.bearing.az_body == pytest.approx(t.bearing.az_cam)
    assert t.geo is None


@pytest.mark.parametrize("frame_kind", ["body", "earth"])
def test_ned_bearing_matches_a_known_direction_with_gimbal(frame_kind):
    # Body-relative: gimbal yawed -10 deg from the 120 deg heading; earth: absolute 110 deg.
    g_yaw = -10.0 if frame_kind == "body" else 110.0
    gq = gimbal_euler_to_quat(0.0, math.radians(15.0), math.radians(g_yaw))
    att = Attitude(
        0.0,
        roll=math.radians(5.0),
        pitch=math.radians(-3.0),
        yaw=math.radians(120.0),
        gimbal_q=gq,
        gimbal_frame=frame_kind,
    )
    az, el = math.radians(113.0), math.radians(14.0)
    px = project_direction(INTR.K, camera_rotation(att), ned_direction(az, el))
    assert px is not None and 0 < px[0] < W and 0 < px[1] < H
    t = TargetGeometry().annotate(_track(*px), FRAME, att, None)
    assert t.bearing.az_ned == pytest.approx(az, abs=1e-9)
    assert t.bearing.el_ned == pytest.approx(el, abs=1e-9)


def test_body_bearing_of_a_pitched_up_gimbal():
    gq = gimbal_euler_to_quat(0.0, math.radians(20.0), math.radians(30.0))
    att = Attitude(0.0, roll=0.0, pitch=math.radians(10.0), yaw=1.0, gimbal_q=gq, gimbal_frame="body")
    t = TargetGeometry().annotate(_track(INTR.cx, INTR.cy), FRAME, att, None)
    assert t.bearing.az_body == pytest.approx(math.radians(30.0))
    assert t.bearing.el_body == pytest.approx(math.radians(20.0))
    r_body = ned_direction(math.radians(30.0), math.radians(20.0))  # FRD components, same formula
    r_ned = euler_to_matrix(0.0, math.radians(10.0), 1.0) @ r_body
    assert t.bearing.el_ned == pytest.approx(math.asin(-r_ned[2]), abs=1e-9)
    assert t.bearing.az_ned == pytest.approx(math.atan2(r_ned[1], r_ned[0]), abs=1e-9)


@pytest.mark.parametrize(
    ("label", "size_m", "true_range"),
    [
        ("drone", GeometryConfig().size_priors["drone"].size_m, 80.0),
        ("bird", GeometryConfig().size_priors["bird"].size_m, 40.0),
        ("helicopter", GeometryConfig().size_priors["helicopter"].size_m, 900.0),
        ("airplane", GeometryConfig().size_priors["airplane"].size_m, 2500.0),
    ],
)
def test_range_from_size_prior_within_sigma(label, size_m, true_range):
    # A target of the prior size (rng varies the true size by 20 %) at a known range.
    rng = np.random.default_rng(0)
    for _ in range(5):
        true_size = size_m * rng.uniform(0.8, 1.2)
        w_px = INTR.fx * true_size / true_range  # extent seen face-on
        trk = _track(150.0, 170.0, w=w_px, h=0.6 * w_px, label=label)
        t = TargetGeometry().annotate(trk, FRAME, None, None)
        assert t.range.prior_class == label
        assert abs(t.range.range_m - true_range) <= t.range.sigma_m
        assert t.bearing.angular_width == pytest.approx(true_size / true_range, rel=0.01)


def test_unknown_label_uses_drone_prior_with_larger_sigma():
    g = TargetGeometry()
    drone = g.annotate(_track(180.0, 180.0, w=4.0, label="drone"), FRAME, None, None).range
    unk = g.annotate(_track(180.0, 180.0, w=4.0, label="unknown"), FRAME, None, None).range
    assert unk.range_m == pytest.approx(drone.range_m)
    assert unk.sigma_m > 2 * drone.sigma_m
    assert unk.prior_class == "unknown"


def test_geolocation_flat_earth_offset():
    att = Attitude(0.0, roll=0.0, pitch=0.0, yaw=0.0)  # looking north, level
    pos = VehiclePosition(0.0, lat_deg=47.0, lon_deg=8.0, alt_m=500.0)
    true_range = 100.0
    w_px = INTR.fx * GeometryConfig().size_priors["drone"].size_m / true_range
    t = TargetGeometry().annotate(_track(INTR.cx, INTR.cy, w=w_px, label="drone"), FRAME, att, pos)
    assert t.range.range_m == pytest.approx(true_range, rel=1e-6)
    assert t.geo.lat_deg == pytest.approx(47.0 + math.degrees(true_range / EARTH_RADIUS_M), abs=1e-9)
    assert t.geo.lon_deg == pytest.approx(8.0, abs=1e-12)
    assert t.geo.alt_m == pytest.approx(500.0, abs=1e-9)
    assert t.geo.sigma_m >= t.range.sigma_m * 0.99
    # Looking east and 30 deg up: the point is east and higher.
    att_e = Attitude(0.0, roll=0.0, pitch=math.radians(30.0), yaw=math.radians(90.0))
    t = TargetGeometry().annotate(_track(INTR.cx, INTR.cy, w=w_px, label="drone"), FRAME, att_e, pos)
    assert t.geo.alt_m == pytest.approx(500.0 + true_range * 0.5, rel=1e-6)
    east_m = math.radians(t.geo.lon_deg - 8.0) * EARTH_RADIUS_M * math.cos(math.radians(47.0))
    assert east_m == pytest.approx(true_range * math.cos(math.radians(30.0)), rel=1e-6)


def test_scaled_frame_uses_scaled_intrinsics_and_bad_attitude_is_tolerated():
    half = Frame(np.zeros((H // 2, W // 2, 3), np.uint8), 0.0, 0, "rgb", INTR)
    bad = Attitude(0.0, roll=math.nan, pitch=0.0, yaw=0.0)
    t = TargetGeometry().annotate(_track(INTR.cx / 2, INTR.cy / 2, w=4.0), half, bad, None)
    assert t.bearing.az_cam == pytest.approx(0.0, abs=1e-12)
    assert t.bearing.az_ned is None
    full = TargetGeometry().annotate(_track(INTR.cx, INTR.cy, w=8.0), FRAME, None, None)
    assert t.bearing.angular_width == pytest.approx(full.bearing.angular_width)


def test_config_validation():
    cfg = validate({"size_priors": {"drone": {"size_m": 0.5, "sigma_rel": 0.2}}}, GeometryConfig, "g.yaml")
    assert cfg.size_priors["drone"].size_m == 0.5
    with pytest.raises(ConfigError, match="size_m"):
        validate({"size_priors": {"drone": {"size_m": -1, "sigma_rel": 0.2}}}, GeometryConfig, "g.yaml")
    with pytest.raises(ConfigError, match="size_measure"):
        validate({"size_measure": "area"}, GeometryConfig, "g.yaml")
