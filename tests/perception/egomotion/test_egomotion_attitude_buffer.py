import math

import numpy as np
import pytest

from perception.egomotion import AttitudeBuffer
from perception.geometry.rotations import camera_rotation, gimbal_euler_to_quat
from perception.types import Attitude


def _att(t, yaw=0.0, pitch=0.0, roll=0.0, gq=None, yawspeed=0.0):
    return Attitude(timestamp=t, roll=roll, pitch=pitch, yaw=yaw, yawspeed=yawspeed, gimbal_q=gq)


def test_interpolates_orientation_and_rates_midway():
    buf = AttitudeBuffer()
    buf.push(_att(0.0, yaw=0.0, pitch=0.1, yawspeed=0.0))
    buf.push(_att(1.0, yaw=0.4, pitch=0.1, yawspeed=1.0))
    a = buf.at(0.25, max_age_s=1.0)
    assert a is not None and a.timestamp == 0.25
    assert a.yaw == pytest.approx(0.1, abs=1e-6)
    assert a.pitch == pytest.approx(0.1, abs=1e-6)
    assert a.yawspeed == pytest.approx(0.25)


def test_yaw_interpolation_takes_the_short_way_across_pi():
    buf = AttitudeBuffer()
    buf.push(_att(0.0, yaw=math.radians(179.0)))
    buf.push(_att(0.1, yaw=math.radians(-179.0)))
    a = buf.at(0.05)
    assert abs(abs(math.degrees(a.yaw)) - 180.0) < 1e-6


def test_gimbal_quaternion_is_slerped():
    q0 = gimbal_euler_to_quat(0.0, 0.0, 0.0)
    q1 = gimbal_euler_to_quat(0.0, math.radians(40.0), 0.0)
    buf = AttitudeBuffer()
    buf.push(_att(0.0, gq=q0))
    buf.push(_att(1.0, gq=q1))
    a = buf.at(0.5, max_age_s=1.0)
    expected = camera_rotation(_att(0.5, gq=gimbal_euler_to_quat(0.0, math.radians(20.0), 0.0)))
    np.testing.assert_allclose(camera_rotation(a), expected, atol=1e-9)


def test_rejects_non_finite_and_out_of_order_with_counts():
    buf = AttitudeBuffer()
    assert buf.push(_att(1.0, yaw=0.2))
    assert not buf.push(_att(2.0, yaw=math.nan))
    assert not buf.push(_att(2.0, gq=(math.inf, 0.0, 0.0, 0.0)))
    assert not buf.push(_att(0.5))  # older than the last sample
    assert not buf.push(_att(1.0))  # same time
    assert buf.rejected_nonfinite == 2 and buf.rejected_out_of_order == 2
    assert len(buf) == 1
    assert buf.at(1.0).yaw == pytest.approx(0.2)


def test_outside_buffer_by_more_than_max_age_is_none():
    buf = AttitudeBuffer()
    assert buf.at(0.0) is None
    buf.push(_att(1.0, yaw=0.1))
    buf.push(_att(2.0, yaw=0.2))
    assert buf.at(2.1, max_age_s=0.2).yaw == pytest.approx(0.2)  # nearest (zero rates), retimed
    assert buf.at(2.1, max_age_s=0.2).timestamp == 2.1
    assert buf.at(2.5, max_age_s=0.2) is None
    assert buf.at(0.85, max_age_s=0.2).yaw == pytest.approx(0.1)
    assert buf.at(0.5, max_age_s=0.2) is None
    # Inside, but in a 1 s gap: the middle is too far from both neighbours.
    assert buf.at(1.5, max_age_s=0.2) is None
    assert buf.at(1.5, max_age_s=0.6).yaw == pytest.approx(0.15, abs=1e-6)
    assert buf.at(math.nan) is None


def test_ring_keeps_the_newest_samples():
    buf = AttitudeBuffer(max_samples=10)
    for k in range(100):
        buf.push(_att(k * 0.02, yaw=k * 0.001))
    assert len(buf) <= 20
    assert buf.at(99 * 0.02).yaw == pytest.approx(0.099)
    assert buf.at(0.0) is None


def test_extrapolates_past_the_newest_sample_vehicle_and_gimbal():
    rate = math.radians(20.0)
    buf = AttitudeBuffer(max_extrapolation_s=0.1)
    for k in range(6):
        t = k * 0.02
        gq = gimbal_euler_to_quat(0.0, math.radians(-10.0) + rate * t, 0.0)
        buf.push(Attitude(t, roll=0.0, pitch=math.radians(5.0), yaw=1.0 + rate * t, gimbal_q=gq))
    a = buf.at(0.14)  # 40 ms after the newest sample
    expected = Attitude(
        0.14,
        roll=0.0,
        pitch=math.radians(5.0),
        yaw=1.0 + rate * 0.14,
        gimbal_q=gimbal_euler_to_quat(0.0, math.radians(-10.0) + rate * 0.14, 0.0),
    )
    np.testing.assert_allclose(camera_rotation(a), camera_rotation(expected), atol=1e-9)
    assert a.timestamp == 0.14
    # The horizon is capped: 0.25 s after the newest sample the rotation stops at +0.1 s.
    far = buf.at(0.35, max_age_s=0.3)
    assert far.yaw == pytest.approx(1.0 + rate * 0.2, abs=1e-9)
    held = AttitudeBuffer(max_extrapolation_s=0.0)
    held.push(Attitude(0.08, roll=0.0, pitch=0.0, yaw=0.2))
    held.push(Attitude(0.1, roll=0.0, pitch=0.0, yaw=0.3))
    assert held.at(0.14).yaw == pytest.approx(0.3)
