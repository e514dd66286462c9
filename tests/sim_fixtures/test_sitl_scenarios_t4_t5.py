"""The logs recorded with sim_fixtures.sitl_record (d_fast_yaw, e_gimbal_sweep) and the scenarios T4,
T5 that fly them: the logs hold what was flown, and the replayed camera turns as the log says."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mavlink_bridge.tlog import read_tlog
from perception.geometry.rotations import matrix_to_euler, quat_to_matrix
from sim_fixtures.replay import SITL_LOG_DIR
from sim_fixtures.scenario import REPLAY_SCENARIOS, get_scenario
from tests.sim_fixtures.camera_rates import camera_yaw_rate_deg

NEW_LOGS = ("d_fast_yaw", "e_gimbal_sweep")


def _log(name: str):
    """t (s), vehicle yaw rate (body z, deg/s), ground speed (m/s), gimbal roll/pitch/unwrapped yaw
    (deg), and the vehicle's unwrapped heading (deg)."""
    # the first ATTITUDE of a segment may come before the mount's first status
    samples = [s for s in read_tlog(SITL_LOG_DIR / f"{name}.tlog") if s[0].gimbal_q is not None]
    t = np.array([a.timestamp for a, _ in samples])
    rate = np.degrees([a.yawspeed for a, _ in samples])
    speed = np.array([0.0 if p is None else math.hypot(p.vn, p.ve) for _, p in samples])
    g = np.degrees([matrix_to_euler(quat_to_matrix(a.gimbal_q)) for a, _ in samples])
    g[:, 2] = np.degrees(np.unwrap(np.radians(g[:, 2])))
    heading = np.degrees(np.unwrap([a.yaw for a, _ in samples]))
    return t, rate, speed, g, heading


def _rate(t: np.ndarray, x: np.ndarray, at: np.ndarray, h: float = 0.05) -> np.ndarray:
    """d x / dt at ``at`` over +-h, as the camera's rate is taken."""
    return (np.interp(at + h, t, x) - np.interp(at - h, t, x)) / (2 * h)


@pytest.mark.parametrize("name", NEW_LOGS)
def test_a_new_log_is_small_at_the_requested_rates_and_every_command_was_accepted(name):
    tlog = SITL_LOG_DIR / f"{name}.tlog"
    assert tlog.stat().st_size <= 1_000_000
    t, _, _, g, _ = _log(name)
    assert len(t) / t[-1] == pytest.approx(50.0, rel=0.03)  # ATTITUDE at 50 Hz, vehicle time
    assert np.abs(g[:, 0]).max() < 1e-3  # servo mount without a roll servo: body-relative, roll 0
    events = json.loads((SITL_LOG_DIR / f"{name}.events.json").read_text())
    assert events[0]["what"] == "segment_start" and events[-1]["what"] == "segment_end"
    acks = [e["ack"] for e in events if e["what"].startswith("cmd ")]
    assert acks and set(acks) == {"MAV_RESULT_ACCEPTED"}
    assert "yaw not reached" not in {e["what"] for e in events}


def test_the_fast_yaw_log_turns_fast_both_ways_hovering_and_translating():
    t, rate, speed, _, _ = _log("d_fast_yaw")
    dt = np.diff(t, prepend=t[0])
    fast = np.abs(rate) > 60.0
    assert rate.max() > 70.0 and rate.min() < -70.0
    assert dt[fast & (speed < 1.0)].sum() > 8.0  # hovering
    assert dt[fast & (speed > 4.0)].sum() > 5.0  # translating


def test_the_gimbal_sweep_log_sweeps_pitch_and_yaw_with_fast_pans_while_the_vehicle_turns_slowly():
    t, rate, _, g, _ = _log("e_gimbal_sweep")
    assert np.abs(rate).max() < 15.0
    assert np.ptp(g[:, 1]) > 35.0 and np.ptp(g[:, 2]) > 140.0
    k = np.searchsorted(t, t + 0.5)[: np.searchsorted(t, t[-1] - 0.5)]
    pan = (g[k, 2] - g[: len(k), 2]) / (t[k] - t[: len(k)])
    assert pan.max() > 50.0 and pan.min() < -50.0


def _start(name: str) -> float:
    from sim_fixtures.suite import scenario_table

    return scenario_table()[name].camera.log_start_s


def test_t4_and_t5_are_replay_scenarios():
    assert REPLAY_SCENARIOS == ["T1", "T2", "T3", "T4", "T5"]


def test_t4s_camera_turns_at_the_logged_yaw_rate_through_the_fast_turns():
    # The logged heading's rate (earth frame): ATTITUDE's yawspeed is about the tilted body's z axis.
    t, _, _, _, heading = _log("d_fast_yaw")
    sc = get_scenario("T4", seed=0, width=96, height=96)
    times = np.arange(0.5, sc.num_frames / sc.fps - 0.5, 0.25)
    cam = np.array([camera_yaw_rate_deg(sc, ts) for ts in times])
    logged = _rate(t, heading, times + _start("T4"))
    # within the mount's vibration and the tilted optical axis' share of the turn
    assert np.abs(cam - logged).max() < 2.0 and np.median(np.abs(cam - logged)) < 1.0
    assert np.abs(cam).max() > 70.0


def test_t5s_camera_turns_with_the_vehicle_and_the_logged_gimbal_and_sees_its_drones():
    t, _, _, g, heading = _log("e_gimbal_sweep")
    sc = get_scenario("T5", seed=0, width=96, height=96)
    times = np.arange(0.5, sc.num_frames / sc.fps - 0.5, 0.25)
    cam = np.array([camera_yaw_rate_deg(sc, ts) for ts in times])
    at = times + _start("T5")
    logged = _rate(t, heading, at) + _rate(t, g[:, 2], at)  # vehicle turn plus the mount's pan
    assert np.abs(cam - logged).max() < 3.0 and np.median(np.abs(cam - logged)) < 1.0
    assert np.abs(cam).max() > 50.0
    seen = set()
    for k in range(0, sc.num_frames, 10):
        seen |= {gt.track_id for gt in sc.render_frame(k).gt}
    assert len(seen) >= 4  # the drones spread over the camera's headings come into view in turn
