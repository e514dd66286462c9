"""The attitude handed to the pipeline can lag, be held at a stream rate and be noisy, like a real
autopilot link; the rendered frames and the ground-truth homography keep the exact attitude."""

from __future__ import annotations

import math

import numpy as np
import pytest

from perception.egomotion import EgoMotionConfig, EgoMotionEstimator
from perception.types import Frame
from sim_fixtures.scenario import get_scenario
from sim_fixtures.sensor import AttitudeErrors


def _yaw_deg(sc, t: float) -> float:
    return math.degrees(sc.reported_attitude(t).yaw)


def test_exact_by_default_and_late_held_noisy_on_request():
    sc = get_scenario("T1", width=96, height=96, duration_s=6.0)
    t = 4.0  # mid-sweep: the logged yaw turns ~20 deg/s
    assert sc.reported_attitude(t) == sc.attitude_at(t)
    rate = math.degrees(sc.attitude_at(t + 0.05).yaw - sc.attitude_at(t - 0.05).yaw) / 0.1
    assert abs(rate) > 15

    sc.attitude_errors = AttitudeErrors(latency_s=0.05)
    lag = _yaw_deg(sc, t) - math.degrees(sc.attitude_at(t).yaw)
    assert lag == pytest.approx(-0.05 * rate, abs=0.2)  # 50 ms behind: ~1 deg at 20 deg/s
    assert sc.reported_attitude(t).timestamp == t  # stamped with the frame time, as an aligned stream

    sc.attitude_errors = AttitudeErrors(rate_hz=10.0)
    assert _yaw_deg(sc, 4.01) == _yaw_deg(sc, 4.09) == pytest.approx(math.degrees(sc.attitude_at(4.0).yaw))

    sc.attitude_errors = AttitudeErrors(noise_deg=0.5)
    noise = [_yaw_deg(sc, k / sc.fps) - math.degrees(sc.attitude_at(k / sc.fps).yaw) for k in range(90)]
    assert 0.3 < float(np.std(noise)) < 0.7
    assert _yaw_deg(sc, 1.0) == _yaw_deg(sc, 1.0)  # deterministic per sample


def test_bad_values_are_refused_at_construction_with_the_field_name():
    with pytest.raises(ValueError, match="latency_s"):
        AttitudeErrors(latency_s=-0.01)
    with pytest.raises(ValueError, match="noise_deg"):
        AttitudeErrors(noise_deg=float("nan"))


def test_flow_corrects_a_held_late_attitude_that_the_imu_cue_alone_follows():
    # T1's 20 deg/s sweep with ATTITUDE held at 50 Hz and 30 ms late: between two frames the IMU delta
    # is off by up to a sample's turn (0.4 deg); the flow-refined homography is back near the truth.
    sc = get_scenario("T1", width=160, height=160, duration_s=4.0)
    sc.attitude_errors = AttitudeErrors(latency_s=0.03, rate_hz=50.0)
    ests = {m: EgoMotionEstimator(EgoMotionConfig(mode=m)) for m in ("imu", "imu+flow")}
    corners = np.array([[0, 0, 1], [160, 0, 1], [0, 160, 1], [160, 160, 1]], float).T
    errs: dict[str, list[float]] = {m: [] for m in ests}
    prev = None
    for f in sc.frames():
        for m, est in ests.items():
            H = est.update(Frame(f.images["rgb"], f.timestamp, f.index, "rgb", sc.intrinsics), f.attitude)
            if prev is not None and f.timestamp >= 1.0:  # the sweep is under way
                a, b = np.asarray(H.matrix) @ corners, sc.homography(prev, f.timestamp) @ corners
                errs[m].append(float(np.max(np.linalg.norm(a[:2] / a[2] - b[:2] / b[2], axis=0))))
        prev = f.timestamp
    imu, fused = float(np.median(errs["imu"])), float(np.median(errs["imu+flow"]))
    assert imu > 0.8 and fused < 0.6 * imu, (imu, fused)
