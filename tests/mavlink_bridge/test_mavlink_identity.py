"""Who the vehicle is and who may command us: a stranger's heartbeat or command changes nothing."""

from __future__ import annotations

import contextlib
import logging
import socket
import time

from mavlink_bridge.bridge import MavlinkBridge
from mavlink_bridge.command_policy import CommandPolicy
from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.mav import connect, mavlink2
from mavlink_bridge.testing import ListBuffer, free_udp_port, wait_for
from mavlink_bridge.vehicle_identity import VehicleIdentity
from sim_fixtures.fake_autopilot import FakeAutopilot
from sim_fixtures.netns import in_own_netns

M = mavlink2


def _bridge(port: int, **kw):
    cfg = MavlinkConfig(
        url=f"udpin:127.0.0.1:{port}",
        link_timeout_s=1.5,
        reconnect_interval_s=0.1,
        command_ack_timeout_s=0.15,
        **kw,
    )
    att = ListBuffer()
    return MavlinkBridge(cfg, att, ListBuffer()), att


def _quad_heartbeat(conn) -> None:
    conn.mav.heartbeat_send(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, M.MAV_STATE_ACTIVE)


@in_own_netns
def test_stranger_early_heartbeat_does_not_take_the_vehicle_id(caplog):
    port = free_udp_port()
    bridge, att = _bridge(port)
    bridge.start()
    stranger = connect(f"udpout:127.0.0.1:{port}", 42, 1)
    try:
        with caplog.at_level(logging.WARNING, logger="mavlink_bridge"):
            # The stranger speaks first, claims to be a quadrotor autopilot and streams attitude.
            _quad_heartbeat(stranger)
            for i in range(20):
                stranger.mav.attitude_send(1000 + i * 20, 1.0, 1.0, 1.0, 0, 0, 0)
            time.sleep(0.3)
            assert bridge.system_id is None  # one heartbeat does not make a vehicle
            fake = FakeAutopilot(f"udpout:127.0.0.1:{port}").start()
            try:
                assert bridge.wait_link(10.0)
                assert bridge.system_id == 1
                _quad_heartbeat(stranger)  # still there: warned about, not adopted
                n0 = len(att.snapshot())
                assert wait_for(lambda: len(att.snapshot()) > n0 + 20, 10.0)
                assert wait_for(lambda: bridge.counters["heartbeats_other"] >= 1, 3.0)
            finally:
                fake.stop()
        assert all(abs(a.roll - 1.0) > 1e-3 for a in att.snapshot())  # only the real autopilot's attitude
        assert any("another autopilot heartbeat from system 42" in r.getMessage() for r in caplog.records)
        assert bridge.status()["system_id"] == 1
    finally:
        stranger.close()
        bridge.stop()


def _track_point(conn, x=0.5, y=0.5) -> None:
    conn.mav.command_long_send(1, 100, M.MAV_CMD_CAMERA_TRACK_POINT, 0, x, y, 0, 0, 0, 0, 0)


def _acks(conn, timeout=1.0) -> list:
    out, end = [], time.monotonic() + timeout
    while time.monotonic() < end:
        m = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.1)
        if m is not None:
            out.append(m)
    return out


@in_own_netns
def test_stranger_track_and_stop_commands_are_refused_with_an_allow_list():
    port = free_udp_port()
    bridge, _ = _bridge(port, system_id=1, command_allowed_sysids=[255])
    bridge.start()
    fake = FakeAutopilot(f"udpout:127.0.0.1:{port}").start()
    stranger = connect(f"udpout:127.0.0.1:{port}", 42, 190)
    gcs = connect(f"udpout:127.0.0.1:{port}", 255, 190)
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    raw.bind(("127.0.0.1", 0))
    raw.settimeout(0.5)
    try:
        assert bridge.wait_link(10.0)
        gcs.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE)
        _track_point(gcs, 0.5, 0.5)
        assert any(a.result == M.MAV_RESULT_ACCEPTED for a in _acks(gcs)), "the allowed GCS gets its ACK"
        n_ok = bridge.counters["track_commands"]
        _track_point(stranger, 0.1, 0.1)
        stranger.mav.command_long_send(0, 0, M.MAV_CMD_CAMERA_STOP_TRACKING, 0, 0, 0, 0, 0, 0, 0, 0)
        assert _acks(stranger) == []  # refused silently: nothing is sent back to a stranger
        assert bridge.counters["track_commands"] == n_ok
        assert bridge.counters["commands_refused_sysid"] == 2
        # A raw sender of a valid REQUEST_MESSAGE from a stranger's sysid gets no bytes at all back.
        req = bytearray(
            M.MAVLink(None, srcSystem=42, srcComponent=1)
            .command_long_encode(1, 100, M.MAV_CMD_REQUEST_MESSAGE, 0, 259, 0, 0, 0, 0, 0, 0)
            .pack(M.MAVLink(None, srcSystem=42, srcComponent=1))
        )
        raw.sendto(bytes(req), ("127.0.0.1", port))
        raw.sendto(b"\x00garbage" * 20, ("127.0.0.1", port))
        got = b""
        end = time.monotonic() + 1.5
        while time.monotonic() < end:
            with contextlib.suppress(TimeoutError):
                got += raw.recv(65535)
        assert got == b"", f"{len(got)} bytes reflected to a stranger"
    finally:
        raw.close()
        stranger.close()
        gcs.close()
        fake.stop()
        bridge.stop()


def test_identity_adopts_only_a_persistent_autopilot_and_policy_defaults():
    ident = VehicleIdentity(adopt_heartbeats=3, adopt_window_s=3.5)
    gcs = (M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID)
    quad = (M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_ARDUPILOTMEGA)
    assert ident.on_heartbeat(255, *gcs, 0.0) == "ignored"
    assert ident.on_heartbeat(42, *quad, 0.0) == "candidate"
    assert ident.on_heartbeat(42, *quad, 5.0) == "candidate"  # too far apart
    assert ident.on_heartbeat(1, *quad, 5.1) == "candidate"
    assert ident.on_heartbeat(1, *quad, 6.1) == "candidate"
    assert ident.on_heartbeat(1, *quad, 7.1) == "adopted" and ident.system_id == 1
    assert ident.on_heartbeat(42, *quad, 7.2) == "other" and ident.system_id == 1
    fixed = VehicleIdentity(configured=7)
    assert fixed.on_heartbeat(1, *quad, 0.0) == "other" and fixed.system_id == 7
    p = CommandPolicy()
    assert p.refusal(1, 1, False) is None and p.refusal(255, 1, False) is None
    assert p.refusal(42, 1, False) == "sysid"
    assert CommandPolicy((200,)).refusal(255, 1, False) == "sysid"
    assert CommandPolicy(require_signed=True).refusal(255, 1, False) == "unsigned"


@in_own_netns
def test_broadcast_request_message_for_camera_information_is_answered():
    port = free_udp_port()
    bridge, _ = _bridge(port, system_id=1)
    bridge.start()
    fake = FakeAutopilot(f"udpout:127.0.0.1:{port}").start()
    gcs = connect(f"udpout:127.0.0.1:{port}", 255, 190)
    try:
        assert bridge.wait_link(10.0)
        gcs.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE)
        gcs.mav.command_long_send(
            0, 0, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_CAMERA_INFORMATION, 0, 0, 0, 0, 0, 0
        )
        info = gcs.recv_match(type="CAMERA_INFORMATION", blocking=True, timeout=3.0)
        assert info is not None and info.get_srcComponent() == 100
        # a broadcast request for a message the camera does not send: no ACK from us (the autopilot answers)
        gcs.mav.command_long_send(
            0, 0, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_ATTITUDE, 0, 0, 0, 0, 0, 0
        )
        acks = [a for a in _acks(gcs, 1.0) if a.get_srcComponent() in (100, 191)]
        assert acks == []
    finally:
        gcs.close()
        fake.stop()
        bridge.stop()
