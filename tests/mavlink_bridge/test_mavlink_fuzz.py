"""Seeded, bounded MAVLink fuzz: random and mutated valid frames of every message the bridge handles.

No exception escapes, the bridge thread neither dies nor hangs, and the counters add up.
"""

from __future__ import annotations

import time

import numpy as np

from mavlink_bridge.bridge import MavlinkBridge
from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.link_counters import link_counters
from mavlink_bridge.mav import mavlink2
from mavlink_bridge.testing import ListBuffer, free_udp_port, wait_for
from sim_fixtures.fake_autopilot import FakeAutopilot
from sim_fixtures.netns import in_own_netns

M = mavlink2
SEED = 12345
N_FRAMES = 4000


def _valid_frame(rng: np.random.Generator) -> bytes:
    """A packed frame of one handled message (picked at random), fields random (NaN/inf/huge floats too)."""
    enc = M.MAVLink(None, srcSystem=int(rng.choice([1, 1, 1, 42, 255, 0])), srcComponent=1)
    f = [float(v) for v in rng.choice([0.0, 1.0, -1.0, 1e30, -1e30, np.nan, np.inf, 3.2, 1.6], 8)]
    u32 = int(rng.integers(0, 2**32))
    cmd = int(
        rng.choice(
            [
                M.MAV_CMD_CAMERA_TRACK_POINT,
                M.MAV_CMD_CAMERA_TRACK_RECTANGLE,
                M.MAV_CMD_CAMERA_STOP_TRACKING,
                M.MAV_CMD_REQUEST_MESSAGE,
                512,
                521,
                522,
                0xFFFF,
            ]
        )
    )
    makers = [
        lambda: enc.heartbeat_encode(int(rng.integers(0, 40)), int(rng.integers(0, 20)), 0, 0, 4),
        lambda: enc.attitude_encode(u32, *f[:6]),
        lambda: enc.gimbal_device_attitude_status_encode(
            1, 154, u32, 12, f[:4], f[4], f[5], f[6], 0, f[7], f[0], 1
        ),
        lambda: enc.global_position_int_encode(
            u32, int(rng.integers(-9e8, 9e8)), int(rng.integers(-18e8, 18e8)), 0, 0, 0, 0, 0, 0
        ),
        lambda: enc.system_time_encode(0, u32),
        lambda: enc.timesync_encode(int(rng.integers(0, 2**62)), int(rng.integers(0, 2**62))),
        lambda: enc.command_ack_encode(
            M.MAV_CMD_SET_MESSAGE_INTERVAL, int(rng.integers(0, 10)), 0, 0, 1, 191
        ),
        lambda: enc.command_long_encode(1, int(rng.choice([0, 100, 191])), cmd, 0, *f[:7]),
        lambda: enc.command_int_encode(
            1, 100, 0, M.MAV_CMD_CAMERA_TRACK_POINT, 0, 0, f[0], f[1], 0, 0, 0, 0, 0.0
        ),
    ]
    return bytes(makers[int(rng.integers(0, len(makers)))]().pack(enc))


def _mutate(frame: bytes, rng: np.random.Generator) -> bytes:
    b = bytearray(frame)
    kind = int(rng.integers(0, 4))
    if kind == 0 and b:  # flip bytes
        for _ in range(int(rng.integers(1, 4))):
            b[int(rng.integers(0, len(b)))] ^= int(rng.integers(1, 256))
    elif kind == 1:  # cut short
        b = b[: int(rng.integers(0, len(b)))]
    elif kind == 2:  # trailing junk / two frames glued
        b += rng.integers(0, 256, int(rng.integers(1, 64)), dtype=np.uint8).tobytes()
    return bytes(b)  # kind 3: the valid frame as is


@in_own_netns
def test_seeded_fuzz_no_exception_no_stuck_thread_counters_add_up():
    import socket

    port = free_udp_port()
    cfg = MavlinkConfig(url=f"udpin:127.0.0.1:{port}", link_timeout_s=1.5, reconnect_interval_s=0.1)
    att = ListBuffer()
    bridge = MavlinkBridge(cfg, att, ListBuffer()).start()
    fake = FakeAutopilot(f"udpout:127.0.0.1:{port}").start()
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rng = np.random.default_rng(SEED)
    try:
        assert bridge.wait_link(10.0)
        for i in range(N_FRAMES):
            if rng.random() < 0.1:
                data = rng.integers(0, 256, int(rng.integers(1, 300)), dtype=np.uint8).tobytes()
            else:
                data = _mutate(_valid_frame(rng), rng)
            tx.sendto(data, ("127.0.0.1", port))
            if i % 200 == 0:
                time.sleep(0.01)  # bounded pace: the kernel buffer must not drop the fuzz itself
        n0 = len(att.snapshot())
        assert wait_for(lambda: len(att.snapshot()) > n0 + 10, 10.0)  # the real link still works
        assert bridge.running and bridge.link_up
        st = bridge.status()
        c = st["counters"]
        assert c.get("rx_errors", 0) == 0 and c.get("link_errors", 0) == 0  # no exception reached the guard
        s = link_counters(c, st["rejections"], {})
        rx = s["rx"]
        assert rx["total"] == c["rx_messages"] > 1000
        assert (
            rx["ok"] + rx["bad"] + rx["foreign"] + sum(s["rejected"].values()) + rx["errors"] == rx["total"]
        )
        assert all(
            np.isfinite([a.roll, a.pitch, a.yaw]).all() and abs(a.pitch) <= np.pi / 2 for a in att.snapshot()
        )
    finally:
        tx.close()
        fake.stop()
        t0 = time.monotonic()
        bridge.stop(timeout=3.0)
        assert not bridge.running and time.monotonic() - t0 < 3.5  # the thread was not stuck
