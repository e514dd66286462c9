"""bench.servo_lag: the servo-lag experiment's camera follows a stepped gimbal at a finite rate."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench.servo_lag import _slewed, _with_servo_lag
from sim_fixtures.scenario import get_scenario


def test_a_step_is_followed_at_the_slew_rate():
    def cmd(t: float) -> np.ndarray:
        return np.array([0.0, 0.0, math.radians(45.0) if t >= 0.5 else 0.0])

    g = _slewed(cmd, 0.0, 1.0, math.radians(600.0))
    assert g(0.49)[2] == 0.0
    assert math.degrees(g(0.55)[2]) == pytest.approx(30.0, abs=1.0)  # 50 ms at 600 deg/s
    assert math.degrees(g(0.6)[2]) == pytest.approx(45.0, abs=1e-6)  # there after 75 ms


def test_t3_reports_the_commanded_step_while_the_camera_slews():
    sc = _with_servo_lag(get_scenario, 600.0)("T3", seed=0, width=64, height=64, duration_s=10.0)
    dt = 1 / sc.fps

    def turn(a, b) -> float:
        r = a.T @ b
        return math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(r) - 1.0) / 2.0))))

    from perception.geometry.rotations import camera_rotation

    # The 47-deg command at 8.3 s: the telemetry jumps, the rendered camera moves 20 deg a frame at
    # most on each axis (yaw 45, pitch 15).
    k = int(8.25 * sc.fps)
    reported = [
        turn(
            camera_rotation(sc.reported_attitude(i * dt)), camera_rotation(sc.reported_attitude((i + 1) * dt))
        )
        for i in range(k, k + 6)
    ]
    rendered = [
        turn(sc.camera_at(i * dt).R_ned_from_cam, sc.camera_at((i + 1) * dt).R_ned_from_cam)
        for i in range(k, k + 6)
    ]
    assert max(reported) > 30.0
    assert max(rendered) < 20.0 * math.sqrt(2)
    # Once the servo is there, the camera is where the telemetry says.
    end = (k + 6) * dt
    assert turn(sc.camera_at(end).R_ned_from_cam, camera_rotation(sc.reported_attitude(end))) < 0.5
