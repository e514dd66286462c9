"""Scenarios T1-T3: the camera flies the attitude (and T3 the gimbal) of the real ArduPilot SITL logs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim_fixtures.fake_autopilot import telemetry_from_tlog
from sim_fixtures.replay import SITL_LOG_DIR
from sim_fixtures.scenario import REPLAY_SCENARIOS, get_scenario
from tests.sim_fixtures.camera_rates import camera_yaw_rate_deg


def test_replay_follows_the_logged_yaw_rate():
    assert REPLAY_SCENARIOS[:3] == ["T1", "T2", "T3"]
    samples = telemetry_from_tlog(SITL_LOG_DIR / "b_yaw_sweep.tlog")
    t = np.array([a.timestamp for a, _ in samples])
    yaw_rate = np.array([a.yawspeed for a, _ in samples])
    sc = get_scenario("T1", seed=0, width=96, height=96)
    for ts in (4.0, 10.0, 15.0):  # scenario time; the replay starts 3 s into the log
        logged = math.degrees(float(np.interp(ts + 3.0, t, yaw_rate)))
        assert abs(camera_yaw_rate_deg(sc, ts) - logged) < 2.0, ts
    rates = [abs(camera_yaw_rate_deg(sc, ts)) for ts in np.arange(0.5, 23.5, 0.5)]
    assert max(rates) > 18.0  # the log's 20 deg/s sweeps


def test_replay_turns_fast_and_keeps_targets_in_view_at_times():
    sc = get_scenario("T2", seed=0, width=96, height=96)
    rates = [abs(camera_yaw_rate_deg(sc, ts)) for ts in np.arange(0.5, 23.5, 0.25)]
    assert max(rates) > 45.0  # sharp corners of the square
    seen = set()
    for k in range(0, sc.num_frames, 30):
        seen |= {g.track_id for g in sc.render_frame(k).gt}
    assert len(seen) >= 3  # the drones ahead of the legs come into view in turn


def _camera_turn_deg(sc, t0: float, t1: float) -> float:
    R = sc.camera_at(t0).R_ned_from_cam.T @ sc.camera_at(t1).R_ned_from_cam  # noqa: N806
    return math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0))))


def test_t3_flies_the_logged_gimbal_and_its_steps():
    from perception.geometry.rotations import matrix_to_euler, quat_to_matrix

    sc = get_scenario("T3", seed=0, width=96, height=96)
    # The pipeline's telemetry carries the logged mount (body-relative), raised 45 deg: log time
    # 11 s (scenario 10 s) is after the (-60, 45) command.
    roll, pitch, yaw = matrix_to_euler(quat_to_matrix(sc.reported_attitude(10.0).gimbal_q))
    assert (math.degrees(pitch), math.degrees(yaw)) == pytest.approx((-15.0, 45.0), abs=0.5)
    # The servo mount's commands arrive as steps (held between 50-Hz samples, so one may straddle a
    # frame time): 47 deg (45 yaw, 15 pitch) over two frames, 113 deg, 99 deg down to the ground,
    # 45 deg back up.
    dt = 1 / sc.fps
    turns = np.array([_camera_turn_deg(sc, k * dt, (k + 1) * dt) for k in range(sc.num_frames - 1)])
    big = np.flatnonzero(turns > 20.0)
    assert len(big) == 4 and turns.max() > 110.0
    k = int(big[0])
    assert _camera_turn_deg(sc, (k - 1) * dt, (k + 2) * dt) == pytest.approx(47.0, abs=1.5)


def test_the_estimator_takes_t3s_gimbal_step_from_the_imu_and_its_slews_from_imu_and_flow():
    from perception.egomotion import EgoMotionEstimator
    from perception.types import Frame

    sc = get_scenario("T3", seed=0, width=160, height=160)
    est = EgoMotionEstimator()
    k_step = next(
        k for k in range(sc.num_frames) if _camera_turn_deg(sc, k / sc.fps, (k + 1) / sc.fps) > 20.0
    )
    for k in (k_step - 1, k_step, k_step + 1):
        f = sc.render_frame(k)
        h = est.update(Frame(f.images["rgb"], f.timestamp, k, "rgb", sc.intrinsics), f.attitude)
        if k == k_step + 1:
            turn = _camera_turn_deg(sc, (k - 1) / sc.fps, k / sc.fps)
            assert h.source == "imu" and est.last_step_deg == pytest.approx(turn, abs=0.01) and turn > 30.0
            np.testing.assert_allclose(h.matrix, sc.homography((k - 1) / sc.fps, k / sc.fps), atol=1e-6)
    # During the gimbal's slew (log 13.3-17.3 s) while the vehicle yaws the other way, flow confirms
    # the IMU rotation of vehicle and mount together.
    est.reset()
    k0 = int(14.0 * sc.fps)
    sources = []
    for k in range(k0, k0 + 4):
        f = sc.render_frame(k)
        sources.append(
            est.update(Frame(f.images["rgb"], f.timestamp, k, "rgb", sc.intrinsics), f.attitude).source
        )
    assert sources[1:] == ["imu+flow"] * 3
