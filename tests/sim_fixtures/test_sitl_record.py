"""sim_fixtures.sitl_record / sitl_manoeuvres without SITL: the segment files it writes and what the
manoeuvre scripts command (the logs it recorded are checked in test_sitl_scenarios_t4_t5.py)."""

from __future__ import annotations

import json
import math

import pytest

from mavlink_bridge.mav import mavlink2
from mavlink_bridge.tlog import read_tlog
from sim_fixtures.sitl_manoeuvres import LOG_NAMES, MANOEUVRES
from sim_fixtures.sitl_record import Segment, main


class _Sink:
    def write(self, buf) -> None:
        pass


def test_a_segment_is_a_tlog_the_loader_reads_and_an_events_file_in_the_logs_format(tmp_path):
    vehicle = mavlink2.MAVLink(_Sink(), srcSystem=1, srcComponent=1)
    companion = mavlink2.MAVLink(_Sink(), srcSystem=255, srcComponent=191)
    seg = Segment(tmp_path, "x_test", boot_ms=1000)
    for k in range(5):
        att = vehicle.attitude_encode(1000 + 20 * k, 0.0, 0.0, 0.1 * k, 0.0, 0.0, 5.0)
        att.pack(vehicle)
        seg.write(att, sent=False)
        hb = companion.heartbeat_encode(18, 8, 0, 0, 0)
        hb.pack(companion)
        seg.write(hb, sent=True)
    seg.event("cmd MAV_CMD_CONDITION_YAW", 1080, params=[90, 20.0, 1, 1, 0, 0, 0], ack="MAV_RESULT_ACCEPTED")
    assert not (tmp_path / "x_test.tlog").exists()  # written under a temporary name until closed
    seg.close(boot_ms=1080)
    samples = read_tlog(tmp_path / "x_test.tlog")  # the companion's own frames are skipped
    assert [round(a.yaw, 3) for a, _ in samples] == [0.0, 0.1, 0.2, 0.3, 0.4]
    assert samples[-1][0].timestamp == pytest.approx(0.08)
    events = json.loads((tmp_path / "x_test.events.json").read_text())
    assert [e["what"] for e in events] == ["segment_start", "cmd MAV_CMD_CONDITION_YAW", "segment_end"]
    assert {"t_host", "t_seg", "time_boot_ms", "what"} <= set(events[1])
    assert events[1]["ack"] == "MAV_RESULT_ACCEPTED"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x_test.events.json", "x_test.tlog"]


class _Kinematic:
    """An operator that integrates what a script commands (heading, gimbal, speed) at 50 Hz."""

    DT = 0.02

    def __init__(self) -> None:
        self.t, self.heading, self.gp, self.gy = 0.0, 0.0, -35.0, 0.0
        self._turn: tuple[float, float] | None = None  # (target heading, rate)
        self._yaw_rate, self._speed, self._grate = 0.0, 0.0, (0.0, 0.0)
        self.samples: list[tuple[float, float, float, float, float, float]] = []

    def _step(self) -> None:
        rate = self._yaw_rate
        if self._turn is not None:
            target, r = self._turn
            rate = math.copysign(min(r, abs(target - self.heading) / self.DT), target - self.heading)
        self.heading += rate * self.DT
        self.gp = min(20.0, max(-90.0, self.gp + self._grate[0] * self.DT))
        self.gy = min(180.0, max(-180.0, self.gy + self._grate[1] * self.DT))
        self.t += self.DT
        self.samples.append((self.t, self.heading, rate, self._speed, self.gp, self.gy))

    def hold(self, seconds: float) -> None:
        for _ in range(round(seconds / self.DT)):
            self._step()

    def yaw(self, angle_deg, rate_deg_s, direction) -> None:
        self._yaw_rate, self._turn = 0.0, (self.heading + direction * angle_deg, rate_deg_s)

    def wait_yaw_reached(self, timeout_s: float) -> None:
        for _ in range(round(timeout_s / self.DT)):
            if self._turn is None or abs(self.heading - self._turn[0]) < 1e-6:
                return
            self._step()
        raise AssertionError("heading not reached")

    def fly(self, v_north, v_east, yaw_rate_deg_s, seconds) -> None:
        self._turn, self._yaw_rate, self._speed = None, yaw_rate_deg_s, math.hypot(v_north, v_east)
        self.hold(seconds)

    def gimbal_angle(self, pitch_deg, yaw_deg) -> None:
        self.gp, self.gy, self._grate = pitch_deg, yaw_deg, (0.0, 0.0)

    def gimbal_rate(self, pitch_deg_s, yaw_deg_s) -> None:
        self._grate = (pitch_deg_s, yaw_deg_s)


def _seconds(samples, cond) -> float:
    return sum(_Kinematic.DT for s in samples if cond(s))


def test_fast_yaw_turns_at_60_to_90_deg_s_hovering_and_translating_within_150_deg():
    op = _Kinematic()
    MANOEUVRES["fast_yaw"](op)
    s = op.samples
    yaws = [x[1] for x in s]
    assert max(yaws) == pytest.approx(150.0, abs=1.0) and min(yaws) == pytest.approx(-150.0, abs=1.0)
    assert max(abs(x[2]) for x in s) <= 90.0
    assert _seconds(s, lambda x: abs(x[2]) >= 60.0 and x[3] == 0.0) > 10.0  # hovering
    assert _seconds(s, lambda x: abs(x[2]) >= 60.0 and x[3] >= 5.0) > 10.0  # translating
    # turns in both directions, with hovers (no turn) between them
    assert _seconds(s, lambda x: x[2] > 0) > 5.0 and _seconds(s, lambda x: x[2] < 0) > 5.0
    assert _seconds(s, lambda x: x[2] == 0.0 and x[3] == 0.0) > 6.0
    assert 35.0 < op.t < 60.0  # a log under 1 MB at the requested rates


def test_gimbal_sweep_sweeps_pitch_and_yaw_with_a_fast_pan_while_the_vehicle_turns_slowly():
    op = _Kinematic()
    MANOEUVRES["gimbal_sweep"](op)
    s = op.samples
    pitch, gyaw = [x[4] for x in s], [x[5] for x in s]
    assert max(pitch) - min(pitch) >= 35.0 and max(gyaw) - min(gyaw) >= 140.0
    assert max(abs(x[2]) for x in s) <= 10.0  # the vehicle turns slowly
    assert max(x[1] for x in s) == pytest.approx(120.0, abs=1.0)
    pan = [abs(b[5] - a[5]) / _Kinematic.DT for a, b in zip(s, s[1:], strict=False)]
    assert _Kinematic.DT * sum(r >= 55.0 for r in pan) >= 4.0  # the fast pans, one each way
    assert 35.0 < op.t < 60.0
    assert set(LOG_NAMES) == set(MANOEUVRES)


def test_the_recorder_says_what_it_needs(capsys):
    with pytest.raises(SystemExit):
        main(["fast_yaw"])
    assert "--arducopter" in capsys.readouterr().err


def test_the_companion_asks_the_logs_rates_and_writes_a_segment_the_loader_reads(tmp_path):
    """Against the fake autopilot (ArduPilot's link behaviour without SITL): the interval requests,
    a commanded turn with its ACK, and the segment's frames both ways."""
    from pymavlink import mavutil

    from mavlink_bridge.testing import free_udp_port
    from perception.types import Attitude
    from sim_fixtures.autopilot import FakeAutopilot
    from sim_fixtures.sitl_record import INTERVALS_HZ, Companion

    port = free_udp_port()
    hover = [(Attitude(k / 50, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), None) for k in range(500)]
    fake = FakeAutopilot(f"udpin:127.0.0.1:{port}", hover).start()
    try:
        comp = Companion(f"udpout:127.0.0.1:{port}")
        comp.pump_until(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1, 10.0, "HEARTBEAT")
        comp.set_intervals()
        comp.pump_until(lambda m: comp.attitude is not None, 5.0, "ATTITUDE")

        def turn(op) -> None:
            op.yaw(30, 60, 1)
            op.wait_yaw_reached(timeout_s=3.0)
            op.hold(0.5)

        seg = comp.fly_segment(tmp_path, "x_turn", turn)
    finally:
        fake.stop()
    asked = {mid: us for mid, us, _ in fake.interval_requests}
    assert asked == {mid: 1e6 / hz for mid, hz in INTERVALS_HZ.items()}
    events = json.loads(seg.events_path.read_text())
    yaw = next(e for e in events if e["what"] == "cmd MAV_CMD_CONDITION_YAW")
    assert yaw["params"][:4] == [30, 60, 1, 1] and yaw["ack"] == "MAV_RESULT_ACCEPTED"
    assert "yaw reached" in [e["what"] for e in events]
    assert len(read_tlog(seg.tlog)) > 20  # ATTITUDE at the fake's rate through the segment
    log = mavutil.mavlink_connection(str(seg.tlog))
    ours = set()
    while (m := log.recv_match()) is not None:
        if (m.get_srcSystem(), m.get_srcComponent()) == (255, 191):
            ours.add(m.get_type())
    assert {"COMMAND_LONG", "HEARTBEAT"} <= ours  # the companion's own frames are in the log too
