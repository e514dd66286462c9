"""Bridge link faults: autopilot killed and restarted (UDP, TCP), garbage, foreign systems, signing."""

from __future__ import annotations

import math
import socket
import time

import numpy as np

from mavlink_bridge.bridge import MavlinkBridge
from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.mav import connect
from mavlink_bridge.testing import ListBuffer, attitude_mapping_errors, free_udp_port, wait_for
from sim_fixtures.fake_autopilot import FakeAutopilot


def _bridge(port: int, **kw):
    cfg = MavlinkConfig(
        url=f"udpin:127.0.0.1:{port}",
        # Well above the 20 ms between the fake autopilot's messages, and above the stalls of a test
        # process starved by a busy CI host, which at 0.6 s now and then counted as a link loss.
        link_timeout_s=1.5,
        reconnect_interval_s=0.1,
        command_ack_timeout_s=0.15,
        **kw,
    )
    att, pos = ListBuffer(), ListBuffer()
    return MavlinkBridge(cfg, att, pos), att, pos


def test_autopilot_killed_and_restarted_bridge_relinks_and_data_flows():
    port = free_udp_port()
    bridge, att, _ = _bridge(port)
    events = []
    bridge.add_link_listener(lambda name, up: events.append((name, up)))
    bridge.start()
    fake = FakeAutopilot(f"udpout:127.0.0.1:{port}").start()
    try:
        assert bridge.wait_link(10.0)
        assert wait_for(lambda: len(att.snapshot()) > 10, 10.0)
        fake.stop()  # killed: the link goes silent
        assert wait_for(lambda: not bridge.status()["link_up"], 10.0)
        assert bridge.running and bridge.status()["links"] == {"autopilot": False}
        time.sleep(0.2)
        n_down = len(att.snapshot())
        fake = FakeAutopilot(f"udpout:127.0.0.1:{port}").start()  # new process: boot clock restarts at 0
        assert bridge.wait_link(10.0)
        assert wait_for(lambda: bridge.counters["timesync_samples"] >= 8, 10.0)
        n1 = len(att.snapshot())
        assert wait_for(lambda: len(att.snapshot()) > n1 + 10, 10.0)
        assert n1 >= n_down
        errs = attitude_mapping_errors(att.snapshot()[n1:], list(fake.sent_attitudes))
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
        assert bridge.wait_link(10.0)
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
        assert wait_for(lambda: len(att.snapshot()) > n0 + 10, 10.0)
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
        assert bridge.wait_link(10.0)
        assert wait_for(lambda: len(att.snapshot()) > 5, 10.0)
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
    cfg = MavlinkConfig(url=f"tcp:127.0.0.1:{port}", link_timeout_s=1.5, reconnect_interval_s=0.1)
    bridge = MavlinkBridge(cfg, att).start()
    time.sleep(0.3)  # nothing listening yet: connection refused, retried
    assert bridge.running and not bridge.link_up and bridge.counters["connect_failures"] >= 1
    fake = FakeAutopilot(f"tcpin:127.0.0.1:{port}").start()
    try:
        assert bridge.wait_link(10.0)
        assert wait_for(lambda: len(att.snapshot()) > 10, 10.0)
        fake.stop()
        assert wait_for(lambda: not bridge.link_up, 10.0)
        fake = FakeAutopilot(f"tcpin:127.0.0.1:{port}").start()
        assert bridge.wait_link(5.0)
        n = len(att.snapshot())
        assert wait_for(lambda: len(att.snapshot()) > n + 10, 10.0)
        assert bridge.counters["connects"] >= 2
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
