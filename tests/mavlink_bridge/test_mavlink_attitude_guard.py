"""Attitude you can trust: impossible values and spoofed timestamps are rejected, counted, no reboot storm."""

from __future__ import annotations

import math
import time

import numpy as np

from mavlink_bridge.attitude_guard import attitude_problem, quaternion_problem
from mavlink_bridge.boot_clock import BootClockWatch
from mavlink_bridge.bridge import MavlinkBridge
from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.mav import connect
from mavlink_bridge.testing import ListBuffer, free_udp_port, wait_for
from sim_fixtures.fake_autopilot import FakeAutopilot
from sim_fixtures.netns import in_own_netns


def test_attitude_and_quaternion_limits():
    z = (0.0, 0.0, 0.0)
    assert attitude_problem(0.1, 0.2, 3.0, z) is None
    assert attitude_problem(0.0, 1e30, 0.0, z) == "pitch_range"
    assert attitude_problem(float("nan"), 0.0, 0.0, z) == "non_finite"
    assert attitude_problem(3.2, 0.0, 0.0, z) == "roll_range"
    assert attitude_problem(0.0, 1.6, 0.0, z) == "pitch_range"
    assert attitude_problem(0.0, 0.0, 4.0, z) == "yaw_range"
    assert attitude_problem(0.0, 0.0, 0.0, (0.0, 50.0, 0.0)) == "rate_range"
    assert attitude_problem(0.0, 0.0, 0.0, (0.0, float("inf"), 0.0)) == "non_finite"
    assert quaternion_problem((1.0, 0.0, 0.0, 0.0)) is None
    assert quaternion_problem((1.002, 0.0, 0.0, 0.0)) == "quaternion_norm"
    assert quaternion_problem((float("nan"), 0.0, 0.0, 0.0)) == "non_finite"


def test_boot_clock_reboot_needs_system_time_or_a_silent_old_clock():
    w = BootClockWatch()
    assert w.observe(100.0, 0.0) == "ok"
    # spoofed times interleaved with the real clock: rejected, never a reboot
    verdicts = []
    for i in range(1, 500):
        now = i * 0.01
        assert w.observe(100.0 + now, now) == "ok"
        verdicts.append(w.observe(float(i % 7), now + 0.001))
    assert set(verdicts) == {"time_back"}
    assert w.observe(5000.0, 5.0) == "time_ahead"
    # a real reboot: the data clock restarts and SYSTEM_TIME on the same new clock confirms it
    assert w.observe(0.2, 5.02) == "time_back"
    assert w.observe(0.4, 5.22, system_time=True) == "reboot"
    assert w.observe(0.5, 5.32) == "ok"
    # without SYSTEM_TIME: the new clock alone, heard for 2 s with the old one silent
    w2 = BootClockWatch()
    w2.observe(100.0, 0.0)
    out = [w2.observe(0.1 * k, 0.1 * k + 0.01) for k in range(1, 30)]
    assert out.count("reboot") == 1 and "ok" in out[out.index("reboot") :]


@in_own_netns
def test_absurd_nan_and_out_of_order_attitude_are_rejected_and_counted_without_reboot_storm():
    port = free_udp_port()
    cfg = MavlinkConfig(url=f"udpin:127.0.0.1:{port}", link_timeout_s=1.5, reconnect_interval_s=0.1)
    att = ListBuffer()
    bridge = MavlinkBridge(cfg, att, ListBuffer()).start()
    fake = FakeAutopilot(f"udpout:127.0.0.1:{port}").start()
    # The spoofer claims the vehicle's own sysid and component: only the values can give it away.
    spoof = connect(f"udpout:127.0.0.1:{port}", 1, 1)
    rng = np.random.default_rng(0)
    try:
        assert bridge.wait_link(10.0)
        assert wait_for(lambda: len(att.snapshot()) > 10, 10.0)
        sent = {"pitch": 0, "nan": 0, "back": 0}
        end = time.monotonic() + 3.0
        while time.monotonic() < end:
            boot = int(fake.boot_s() * 1000)
            spoof.mav.attitude_send(boot, 0.0, 1e30, 0.0, 0, 0, 0)
            spoof.mav.attitude_send(boot, float("nan"), 0.0, 0.0, 0, 0, 0)
            spoof.mav.attitude_send(int(rng.integers(0, max(1, boot - 1000))), 0.3, 0.3, 0.3, 0, 0, 0)
            sent["pitch"] += 1
            sent["nan"] += 1
            sent["back"] += 1
            time.sleep(0.005)
        time.sleep(0.3)
        st = bridge.status()
        rej = st["rejections"]
        assert st["counters"].get("autopilot_reboots", 0) == 0
        assert rej["attitude_pitch_range"] >= 0.9 * sent["pitch"]
        assert rej["attitude_non_finite"] >= 0.9 * sent["nan"]
        assert rej["time_back"] >= 0.9 * sent["back"]
        # nothing impossible or spoofed in the buffer; the real attitude kept flowing
        got = att.snapshot()
        assert all(abs(a.pitch) < 0.5 and math.isfinite(a.roll) and abs(a.roll - 0.3) > 1e-4 for a in got)
        assert st["attitude_rate_hz"] > 30.0
        assert st["intervals"]["ATTITUDE"]["attempts"] <= 2  # no storm of re-requests
    finally:
        spoof.close()
        fake.stop()
        bridge.stop()
