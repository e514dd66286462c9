"""The defects seen against real ArduPilot SITL, each reproduced against the fake autopilot.

Every test here failed before its fix: the fake did not model the behaviour, or the bridge did not
handle it. What real SITL did is in docs/SITL.md.
"""

from __future__ import annotations

import math
import socket
import time

from mavlink_bridge.bridge import MavlinkBridge
from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.mav import mavlink2 as M
from mavlink_bridge.targets import FrameSnapshot, TargetInfo
from mavlink_bridge.testing import ListBuffer, free_udp_port, wait_for
from perception.types import Bearing, GeoPoint
from sim_fixtures.autopilot import FakeAutopilot, FakeMavProxy
from sim_fixtures.autopilot.peer import Peer


def test_attitude_rate_reset_by_a_gcs_request_data_stream_is_requested_again():
    """Defect 2: MAVProxy's REQUEST_DATA_STREAM drops ATTITUDE from 50 to 4 Hz on the shared link."""
    ap, out_bridge, out_gcs = free_udp_port(), free_udp_port(), free_udp_port()
    fake = FakeAutopilot(f"udpin:127.0.0.1:{ap}").start()
    proxy = FakeMavProxy(
        f"udpout:127.0.0.1:{ap}",
        [f"udpout:127.0.0.1:{out_bridge}", f"udpin:127.0.0.1:{out_gcs}"],
        # After the bridge has adopted the vehicle (a few heartbeats) and set its intervals, as
        # MAVProxy's periodic request arrives on a link that is already running.
        first_request_s=4.0,
        stream_request_interval_s=60.0,
    ).start()
    att = ListBuffer()
    bridge = MavlinkBridge(MavlinkConfig(url=f"udpin:127.0.0.1:{out_bridge}"), att).start()
    try:
        assert wait_for(lambda: bridge.status()["intervals"]["ATTITUDE"]["state"] == "accepted", 4.0)
        assert wait_for(lambda: proxy.stream_requests_sent == 1, 4.0)
        assert wait_for(lambda: fake.rates_hz[M.MAVLINK_MSG_ID_ATTITUDE] == 4.0, 1.0)
        # Below half the rate for > 2 s: asked again, and the rate comes back.
        assert wait_for(lambda: bridge.counters["rate_rerequests"] >= 1, 4.0)
        assert wait_for(lambda: fake.rates_hz[M.MAVLINK_MSG_ID_ATTITUDE] == 50.0, 1.0)
        time.sleep(1.2)
        st = bridge.status()["intervals"]["ATTITUDE"]
        assert st["received_hz"] is not None and st["received_hz"] > 25.0
        assert st["rerequests"] >= 1
        # Warned once per stream the reset took below half its rate (ATTITUDE, gimbal; position at
        # 4 of 10 Hz sits on the edge of its window), never again for the same stream.
        n_warn = bridge.counters["rate_warnings"]
        assert 2 <= n_warn <= 3
        time.sleep(1.0)
        assert bridge.counters["rate_warnings"] == n_warn
    finally:
        bridge.stop()
        proxy.stop()
        fake.stop()


def free_tcp_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def _companion_wiring(bridge_cfg: dict, **fake_kw):
    """The wiring that works on SITL: the GCS on SERIAL0, the companion (the bridge) on SERIAL1."""
    p0, p1 = free_udp_port(), free_tcp_port()
    # SERIAL1 as SITL serves it (--serial1 tcp:5762): the autopilot listens, the companion connects.
    fake = FakeAutopilot(f"udpin:127.0.0.1:{p0}", serial_urls=[f"tcpin:127.0.0.1:{p1}"], **fake_kw).start()
    gcs = Peer(f"udpout:127.0.0.1:{p0}")
    bridge = MavlinkBridge(MavlinkConfig(url=f"tcp:127.0.0.1:{p1}", **bridge_cfg)).start()
    return fake, gcs, bridge


def _target(tid: int, range_m: float, az_deg: float = 0.0, geo=None) -> TargetInfo:
    az = math.radians(az_deg)
    return TargetInfo(
        tid,
        (10.0, 10.0, 30.0, 30.0),
        0.9,
        True,
        False,
        "drone",
        Bearing(az, 0.0, az, 0.0),
        range_m,
        geo,
        range_sigma_m=0.2 * range_m,  # a locked class's spread: within the gate for ADSB / obstacles
    )


def _snap(targets) -> FrameSnapshot:
    return FrameSnapshot(time.monotonic(), time.monotonic(), 640, 480, tuple(targets), 10.0, len(targets))


def test_the_gcs_sees_the_camera_when_the_companion_is_on_an_autopilot_serial_port():
    """Defect 1: on a MAVProxy output the camera is hidden; on SERIAL1 ArduPilot routes it to the GCS."""
    fake, gcs, bridge = _companion_wiring({})
    try:
        assert bridge.wait_link(3.0)
        assert gcs.wait("HEARTBEAT", 3.0, lambda m: (m.get_srcSystem(), m.get_srcComponent()) == (1, 100))
        assert gcs.wait("HEARTBEAT", 1.0, lambda m: m.get_srcComponent() == 191)
        ack = gcs.command((1, 100), M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_CAMERA_INFORMATION)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED and ack.get_srcComponent() == 100
        info = gcs.wait("CAMERA_INFORMATION", 2.0)
        assert info is not None and info.flags & M.CAMERA_CAP_FLAGS_HAS_TRACKING_RECTANGLE
        assert gcs.wait("CAMERA_TRACKING_IMAGE_STATUS", 2.0) is not None
        # The bridge's own heartbeats are not forwarded back to it: ArduPilot heard them on its link.
        assert fake.forwarded[("HEARTBEAT", 1)] == 0 and fake.forwarded[("HEARTBEAT", 0)] > 0
    finally:
        bridge.stop()
        gcs.close()
        fake.stop()


def test_obstacle_distances_reach_the_gcs_as_distance_sensor_within_uint16_centimetres():
    """Defect 4: max 2000 m wrapped to 33.92 m in ArduPilot's DISTANCE_SENSOR ("current > max")."""
    fake, gcs, bridge = _companion_wiring({"send_obstacle_distance_3d": True}, params={"PRX1_TYPE": 2})
    try:
        assert bridge.wait_link(3.0)
        for _ in range(20):
            bridge.submit(_snap([_target(1, 120.0), _target(2, 900.0, 90.0), _target(3, 40.0, 180.0)]))
            gcs.pump(0.05)
        ds = [m for m in gcs.of("DISTANCE_SENSOR")]
        assert ds, "ArduPilot's proximity output reached the GCS"
        assert all(m.max_distance == 65500 and m.current_distance <= m.max_distance for m in ds)
        assert {m.orientation for m in ds} == {0, 4}  # 120 m ahead and 40 m behind: one frame, one set
        assert bridge.status()["counters"]["obstacles_beyond_max"] >= 20  # 900 m: not sent, counted
    finally:
        bridge.stop()
        gcs.close()
        fake.stop()


def test_the_vehicle_arms_with_prx1_type_2_before_any_target_is_seen():
    """Defect 5: PRX1_TYPE=2 refused arming ("PRX1: No Data") until the first target existed."""
    fake, gcs, bridge = _companion_wiring({"send_obstacle_distance_3d": True}, params={"PRX1_TYPE": 2})
    try:
        assert bridge.wait_link(3.0)
        gcs.pump(0.5)
        ack = gcs.command((1, 1), M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED, [m.text for m in gcs.of("STATUSTEXT")]
        assert fake.vehicle.armed and not fake.vehicle.prx_sectors  # data, and nothing near
    finally:
        bridge.stop()
        gcs.close()
        fake.stop()


def test_adsb_reaches_the_gcs_on_the_second_endpoint_while_ardupilot_consumes_its_copy():
    """Defect 6: ArduPilot (ADSB_TYPE=1) keeps ADSB_VEHICLE and never forwards it to the GCS."""
    gcs_port = free_udp_port()
    qgc_udp = Peer(f"udpin:127.0.0.1:{gcs_port}")  # QGC listening on its UDP port
    fake, gcs, bridge = _companion_wiring(
        {"send_adsb": True, "gcs_url": f"udpout:127.0.0.1:{gcs_port}"}, params={"ADSB_TYPE": 1}
    )
    try:
        assert bridge.wait_link(3.0)
        pos = fake.sample_at(fake.boot_s())[1]
        geo = GeoPoint(pos.lat_deg + 0.0005, pos.lon_deg, pos.alt_m + 10.0)
        for _ in range(12):
            bridge.submit(_snap([_target(7, 80.0, 0.0, geo)]))
            qgc_udp.pump(0.05)
            gcs.pump(0.05)
        adsb = qgc_udp.wait("ADSB_VEHICLE", 2.0)
        assert adsb is not None and adsb.get_srcSystem() == 1 and adsb.get_srcComponent() == 191
        assert abs(adsb.lat * 1e-7 - geo.lat_deg) < 1e-6
        assert qgc_udp.of("HEARTBEAT", (1, 191)), "the endpoint carries our heartbeat (QGC keeps the link)"
        assert not gcs.of("ADSB_VEHICLE"), "the autopilot's GCS link never gets it"
        assert fake.received[("ADSB_VEHICLE", 1, 191)] >= 1 and fake.vehicle.adsb  # avoidance still has it
        assert bridge.status()["gcs_link"]["open"]
    finally:
        bridge.stop()
        gcs.close()
        qgc_udp.close()
        fake.stop()
