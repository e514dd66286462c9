"""Bridge against the fake autopilot on loopback: attitude in, link faults, interval ACKs."""

from __future__ import annotations

import math
import socket
import time

import numpy as np

from mavlink_bridge.bridge import MavlinkBridge
from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.mav import connect, mavlink2
from mavlink_bridge.testing import ListBuffer, free_udp_port, wait_for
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


def _match_error(att_list, sent) -> list[float]:
    """Time-mapping error of each received attitude against the ATTITUDE the fake sent with it."""
    by_ms = {}
    for s in sent:
        by_ms.setdefault((round(s.roll, 6), round(s.yaw, 6)), []).append(s)
    errs = []
    for a in att_list:
        cands = by_ms.get((round(a.roll, 6), round(a.yaw, 6)))
        assert cands, f"attitude {a} was never sent"
        s = min(cands, key=lambda c: abs(c.t_true - a.timestamp))
        assert abs(a.pitch - s.pitch) < 1e-6 and abs(a.roll - s.roll) < 1e-6 and abs(a.yaw - s.yaw) < 1e-6
        errs.append(a.timestamp - s.t_true)
    return errs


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
        errs = _match_error(got, list(fake.sent_attitudes))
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


def test_autopilot_killed_and_restarted_bridge_relinks_and_data_flows():
    port = free_udp_port()
    bridge, att, _ = _bridge(port)
    events = []
    bridge.add_link_listener(lambda name, up: events.append((name, up)))
    bridge.start()
    fake = FakeAutopilot(f"udpout:127.0.0.1:{port}").start()
    try:
        assert bridge.wait_link(3.0)
        assert wait_for(lambda: len(att.snapshot()) > 10, 3.0)
        fake.stop()  # killed: the link goes silent
        assert wait_for(lambda: not bridge.status()["link_up"], 3.0)
        assert bridge.running and bridge.status()["links"] == {"autopilot": False}
        time.sleep(0.2)
        n_down = len(att.snapshot())
        fake = FakeAutopilot(f"udpout:127.0.0.1:{port}").start()  # new process: boot clock restarts at 0
        assert bridge.wait_link(3.0)
        assert wait_for(lambda: bridge.counters["timesync_samples"] >= 8, 3.0)
        n1 = len(att.snapshot())
        assert wait_for(lambda: len(att.snapshot()) > n1 + 10, 3.0)
        assert n1 >= n_down
        errs = _match_error(att.snapshot()[n1:], list(fake.sent_attitudes))
        assert max(abs(e) for e in errs) < 5e-3  # mapped with the new autopilot's clock
        st = bridge.status()
        assert st["counters"]["link_losses"] == 1 and st["counters"]["link_ups"] == 2
        assert all(v["state"] == "accepted" for v in st["intervals"].values())  # re-requested
        assert fake.interval_requests  # the new autopilot got the requests again
        assert events == [("autopilot", True), ("autopilot", False), ("autopilot", True)]
    finally:
        fake.stop()
        bridge.stop()


def test_garbage_and_foreign_messages_are_ignored():
    port = free_udp_port()
    bridge, att, _ = _bridge(port)
    bridge.start()
    fake = FakeAutopilot(f"udpout:127.0.0.1:{port}").start()
    junk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    other = connect(f"udpout:127.0.0.1:{port}", 42, 1)
    try:
        assert bridge.wait_link(3.0)
        rng = np.random.default_rng(0)
        for i in range(200):
            junk.sendto(
                rng.integers(0, 256, int(rng.integers(1, 300)), dtype=np.uint8).tobytes(), ("127.0.0.1", port)
            )
            if i % 20 == 0:  # truncated / corrupted MAVLink frames too
                buf = bytearray(
                    fake._conn.mav.attitude_encode(1, 9.0, 9.0, 9.0, 0, 0, 0).pack(fake._conn.mav)
                )
                buf[-3] ^= 0xFF
                junk.sendto(bytes(buf), ("127.0.0.1", port))
                junk.sendto(bytes(buf[:7]), ("127.0.0.1", port))
            # a different vehicle's attitude must not reach our buffer
            other.mav.attitude_send(int(time.monotonic() * 1000) % 100000, 1.0, 1.0, 1.0, 0, 0, 0)
        n0 = len(att.snapshot())
        assert wait_for(lambda: len(att.snapshot()) > n0 + 10, 3.0)
        assert bridge.running and bridge.link_up
        assert all(abs(a.roll - 1.0) > 1e-3 and abs(a.roll - 9.0) > 1e-3 for a in att.snapshot())
        c = bridge.status()["counters"]
        assert c.get("rx_foreign", 0) >= 20 and c.get("rx_bad", 0) >= 1
    finally:
        junk.close()
        other.close()
        fake.stop()
        bridge.stop()


def test_signed_link_accepts_signed_and_rejects_unsigned():
    port = free_udp_port()
    bridge, att, _ = _bridge(port, signing_key="correct horse battery staple")
    bridge.start()
    fake = FakeAutopilot(f"udpout:127.0.0.1:{port}")
    fake.start()
    try:
        time.sleep(0.8)
        assert not bridge.link_up and not att.snapshot()  # unsigned autopilot: ignored
        fake.stop()
        fake = FakeAutopilot(f"udpout:127.0.0.1:{port}")
        fake.start()
        from mavlink_bridge.mav import signing_secret

        fake._conn.setup_signing(signing_secret("correct horse battery staple"), sign_outgoing=True)
        assert bridge.wait_link(3.0)
        assert wait_for(lambda: len(att.snapshot()) > 5, 3.0)
        # what we send is signed (MAVLink 2 incompat flag 0x01)
        msg = fake.last_received.get("HEARTBEAT")
        assert msg is not None and msg._signed
        assert math.isfinite(att.snapshot()[-1].roll)
    finally:
        fake.stop()
        bridge.stop()


def test_tcp_link_autopilot_restart_reconnects():
    """SITL style: the autopilot serves TCP, the bridge is the client and must reconnect by itself."""
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    att = ListBuffer()
    cfg = MavlinkConfig(url=f"tcp:127.0.0.1:{port}", link_timeout_s=0.6, reconnect_interval_s=0.1)
    bridge = MavlinkBridge(cfg, att).start()
    time.sleep(0.3)  # nothing listening yet: connection refused, retried
    assert bridge.running and not bridge.link_up and bridge.counters["connect_failures"] >= 1
    fake = FakeAutopilot(f"tcpin:127.0.0.1:{port}").start()
    try:
        assert bridge.wait_link(3.0)
        assert wait_for(lambda: len(att.snapshot()) > 10, 3.0)
        fake.stop()
        assert wait_for(lambda: not bridge.link_up, 3.0)
        fake = FakeAutopilot(f"tcpin:127.0.0.1:{port}").start()
        assert bridge.wait_link(5.0)
        n = len(att.snapshot())
        assert wait_for(lambda: len(att.snapshot()) > n + 10, 3.0)
        assert bridge.counters["connects"] >= 2
    finally:
        fake.stop()
        bridge.stop()


def test_pipeline_buffers_interpolate_the_autopilot_attitude_at_frame_time():
    """With the real AttitudeBuffer / PositionBuffer: at(t) is the autopilot's attitude at host time t."""
    from app.runtime.position import PositionBuffer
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


def test_idle_bridge_does_not_spin():
    """No autopilot, no frames: the thread sleeps between its 1 Hz jobs instead of polling."""
    import resource

    bridge = MavlinkBridge(MavlinkConfig(url=f"udpin:127.0.0.1:{free_udp_port()}", system_id=1)).start()
    try:
        time.sleep(0.2)
        r0, t0 = resource.getrusage(resource.RUSAGE_SELF), time.monotonic()
        time.sleep(1.0)
        r1, t1 = resource.getrusage(resource.RUSAGE_SELF), time.monotonic()
        cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
        assert cpu / (t1 - t0) < 0.1
        assert bridge.counters["tx_messages"] >= 2  # still heartbeating
    finally:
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
        errs = _match_error(att.snapshot()[n0:], list(fake.sent_attitudes))
        assert len(errs) > 10 and max(abs(e) for e in errs) < 2.5e-3, errs
    finally:
        fake.stop()
        bridge.stop()
