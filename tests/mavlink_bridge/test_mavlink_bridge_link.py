"""Bridge against the fake autopilot on loopback: attitude in, time mapping, interval ACKs."""

from __future__ import annotations

import time

import numpy as np

from mavlink_bridge.bridge import MavlinkBridge
from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.mav import mavlink2
from mavlink_bridge.testing import ListBuffer, attitude_mapping_errors, free_udp_port, wait_for
from sim_fixtures.fake_autopilot import FakeAutopilot


def _bridge(port: int, **kw):
    cfg = MavlinkConfig(
        url=f"udpin:127.0.0.1:{port}",
        link_timeout_s=0.6,
        reconnect_interval_s=0.1,
        command_ack_timeout_s=0.15,
        **kw,
    )
    att, pos = ListBuffer(), ListBuffer()
    return MavlinkBridge(cfg, att, pos), att, pos


def test_attitude_equals_what_the_autopilot_sent_after_time_mapping(sitl_samples):
    port = free_udp_port()
    bridge, att, pos = _bridge(port)
    bridge.start()
    fake = FakeAutopilot(f"udpout:127.0.0.1:{port}", sitl_samples).start()
    try:
        assert bridge.wait_link(3.0)
        assert wait_for(lambda: bridge.counters["timesync_samples"] >= 5, 3.0)
        n0 = len(att.snapshot())
        time.sleep(0.6)
        got = att.snapshot()[n0:]
        assert len(got) >= 15  # 50 Hz asked
        errs = attitude_mapping_errors(got, list(fake.sent_attitudes))
        # host clock and autopilot boot clock differ by the fake's start time; mapped within 5 ms
        assert max(abs(e) for e in errs) < 5e-3, errs
        assert abs(fake.t_start - (bridge.clock.offset()[0])) < 5e-3
        # gimbal attached, body frame (ArduPilot servo mount), normalised
        g = [a for a in got if a.gimbal_q is not None]
        assert len(g) >= len(got) // 2 and all(a.gimbal_frame == "body" for a in g)
        assert abs(np.linalg.norm(g[-1].gimbal_q) - 1.0) < 1e-6
        # position decoded in degrees / metres and host time
        p = pos.snapshot()
        assert p and abs(p[-1].lat_deg - sitl_samples[-1][1].lat_deg) < 1e-3
        assert abs(p[-1].timestamp - time.monotonic()) < 0.5
        st = bridge.status()
        assert st["link_up"] and st["links"] == {"autopilot": True} and st["system_id"] == 1
        assert all(v["state"] == "accepted" for v in st["intervals"].values())
        # the autopilot saw our two components' heartbeats
        assert fake.received[("HEARTBEAT", 1, 191)] >= 1 and fake.received[("HEARTBEAT", 1, 100)] >= 1
        hb = fake.last_received["HEARTBEAT"]
        assert hb.autopilot == mavlink2.MAV_AUTOPILOT_INVALID
    finally:
        fake.stop()
        bridge.stop()


def test_set_message_interval_ack_is_checked_and_retried():
    port = free_udp_port()
    bridge, att, _ = _bridge(port, attitude_rate_hz=25.0)
    bridge.start()
    # The first two commands get lost (no ACK): the bridge must resend the ATTITUDE request.
    fake = FakeAutopilot(f"udpout:127.0.0.1:{port}", ignore_interval_commands=2).start()
    try:
        assert bridge.wait_link(3.0)
        assert wait_for(
            lambda: all(v["state"] == "accepted" for v in bridge.status()["intervals"].values()), 4.0
        )
        st = bridge.status()["intervals"]
        assert st["ATTITUDE"]["attempts"] == 3
        first = [r for r in fake.interval_requests if r[0] == mavlink2.MAVLINK_MSG_ID_ATTITUDE]
        assert [r[2] for r in first] == [0, 1, 2]  # confirmation counts the resends
        assert all(abs(r[1] - 40000) < 1 for r in first)  # 25 Hz -> 40000 us
        assert fake.rates_hz[mavlink2.MAVLINK_MSG_ID_ATTITUDE] == 25.0
        # the fake now streams at the requested 25 Hz
        n0 = len(att.snapshot())
        time.sleep(1.0)
        assert 17 <= len(att.snapshot()) - n0 <= 30
    finally:
        fake.stop()
        bridge.stop()


def test_rejected_interval_is_not_retried_forever():
    port = free_udp_port()
    bridge, _, _ = _bridge(port, command_retries=1)
    bridge.start()
    fake = FakeAutopilot(f"udpout:127.0.0.1:{port}", ignore_interval_commands=100).start()
    try:
        assert bridge.wait_link(3.0)
        assert wait_for(lambda: bridge.status()["intervals"]["ATTITUDE"]["state"] == "no_ack", 3.0)
        assert bridge.status()["intervals"]["ATTITUDE"]["attempts"] == 2
        assert bridge.running and bridge.link_up  # no ACK is reported, never fatal
    finally:
        fake.stop()
        bridge.stop()


def test_pipeline_buffers_interpolate_the_autopilot_attitude_at_frame_time():
    """With the real AttitudeBuffer / PositionBuffer: at(t) is the autopilot's attitude at host time t."""
    from app.sources.position import PositionBuffer
    from perception.egomotion import AttitudeBuffer

    port = free_udp_port()
    att, pos = AttitudeBuffer(), PositionBuffer()
    bridge = MavlinkBridge(MavlinkConfig(url=f"udpin:127.0.0.1:{port}"), att, pos).start()
    fake = FakeAutopilot(f"udpout:127.0.0.1:{port}").start()  # smooth synthetic telemetry
    try:
        assert bridge.wait_link(3.0)
        assert wait_for(lambda: bridge.counters["timesync_samples"] >= 5 and len(att) > 20, 3.0)
        time.sleep(0.3)
        now = time.monotonic()
        for dt in (0.25, 0.2, 0.13, 0.07, 0.031):
            t = now - dt  # a "frame" captured dt seconds ago
            a = att.at(t)
            truth, _ = fake.sample_at(fake.boot_s(t))
            assert a is not None and abs(a.timestamp - t) < 1e-9
            for k in ("roll", "pitch", "yaw"):  # sample-and-hold at 50 Hz of slow motion: < 2 mrad
                assert abs(getattr(a, k) - getattr(truth, k)) < 2e-3, (k, dt)
            assert a.gimbal_q is not None and np.allclose(a.gimbal_q, truth.gimbal_q, atol=5e-3)
        p = pos.at(now)
        assert p is not None and abs(p.lat_deg - 47.397742) < 1e-4 and p.relative_alt_m == 30.0
        assert att.rejected_out_of_order == 0 and att.rejected_nonfinite == 0
    finally:
        fake.stop()
        bridge.stop()


def test_mapping_holds_with_a_drifting_autopilot_clock():
    """ArduPilot's clock runs ~135 ppm slow on SITL; exaggerated here to 1000 ppm."""
    port = free_udp_port()
    bridge, att, _ = _bridge(port, timesync_interval_s=0.2)
    bridge.start()
    fake = FakeAutopilot(f"udpout:127.0.0.1:{port}", clock_drift_ppm=-1000.0).start()
    try:
        assert bridge.wait_link(3.0)
        time.sleep(2.0)  # the offset moves by 2 ms meanwhile
        n0 = len(att.snapshot())
        time.sleep(0.5)
        errs = attitude_mapping_errors(att.snapshot()[n0:], list(fake.sent_attitudes))
        assert len(errs) > 10 and max(abs(e) for e in errs) < 2.5e-3, errs
    finally:
        fake.stop()
        bridge.stop()
