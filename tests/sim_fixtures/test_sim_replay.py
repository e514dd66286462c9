"""Scenarios T1/T2: the camera flies the attitude of the real ArduPilot SITL logs."""

from __future__ import annotations

import math

import numpy as np

from sim_fixtures.fake_autopilot import telemetry_from_tlog
from sim_fixtures.replay import SITL_LOG_DIR
from sim_fixtures.scenario import REPLAY_SCENARIOS, get_scenario


def _camera_yaw_rate_deg(sc, t: float, h: float = 0.05) -> float:
    def fwd(tt: float) -> np.ndarray:
        return sc.camera_at(tt).R_ned_from_cam[:, 2]  # optical axis in NED

    a, b = fwd(t - h), fwd(t + h)
    da = math.atan2(b[1], b[0]) - math.atan2(a[1], a[0])
    da = (da + math.pi) % (2 * math.pi) - math.pi
    return math.degrees(da / (2 * h))


def test_replay_follows_the_logged_yaw_rate():
    assert REPLAY_SCENARIOS == ["T1", "T2"]
    samples = telemetry_from_tlog(SITL_LOG_DIR / "b_yaw_sweep.tlog")
    t = np.array([a.timestamp for a, _ in samples])
    yaw_rate = np.array([a.yawspeed for a, _ in samples])
    sc = get_scenario("T1", seed=0, width=96, height=96)
    for ts in (4.0, 10.0, 15.0):  # scenario time; the replay starts 3 s into the log
        logged = math.degrees(float(np.interp(ts + 3.0, t, yaw_rate)))
        assert abs(_camera_yaw_rate_deg(sc, ts) - logged) < 2.0, ts
    rates = [abs(_camera_yaw_rate_deg(sc, ts)) for ts in np.arange(0.5, 23.5, 0.5)]
    assert max(rates) > 18.0  # the log's 20 deg/s sweeps


def test_replay_turns_fast_and_keeps_targets_in_view_at_times():
    sc = get_scenario("T2", seed=0, width=96, height=96)
    rates = [abs(_camera_yaw_rate_deg(sc, ts)) for ts in np.arange(0.5, 23.5, 0.25)]
    assert max(rates) > 45.0  # sharp corners of the square
    seen = set()
    for k in range(0, sc.num_frames, 30):
        seen |= {g.track_id for g in sc.render_frame(k).gt}
    assert len(seen) >= 3  # the drones ahead of the legs come into view in turn
