"""The fake autopilot behaves like ArduPilot where the companion meets it (one test per behaviour).

Each link of the fake listens (``udpin``); the clients talk first, as a GCS or companion does.
"""

from __future__ import annotations

import math
import time

import pytest

from mavlink_bridge.mav import mavlink2 as M
from mavlink_bridge.testing import free_udp_port, wait_for
from sim_fixtures.autopilot import FakeAutopilot, FakeMavProxy
from sim_fixtures.autopilot.peer import Peer
from sim_fixtures.autopilot.routing import Router


def Client(port: int, sysid: int, compid: int, mav_type: int = M.MAV_TYPE_GCS) -> Peer:  # noqa: N802
    return Peer(f"udpout:127.0.0.1:{port}", sysid, compid, mav_type)


@pytest.fixture
def two_links():
    """A fake with SERIAL0 (GCS) and SERIAL1 (companion) links; yields (fake, gcs, companion)."""
    p0, p1 = free_udp_port(), free_udp_port()

    def make(**kw):
        fake = FakeAutopilot(f"udpin:127.0.0.1:{p0}", serial_urls=[f"udpin:127.0.0.1:{p1}"], **kw).start()
        gcs = Client(p0, 255, 190)
        comp = Client(p1, 1, 191, M.MAV_TYPE_ONBOARD_CONTROLLER)
        made.append((fake, gcs, comp))
        return fake, gcs, comp

    made: list = []
    yield make
    for fake, gcs, comp in made:
        fake.stop()
        gcs.close()
        comp.close()


def test_heartbeats_are_routed_between_links_but_never_back_to_where_the_sender_was_heard():
    r = Router(1, 1)

    def hb(src, comp):
        return M.MAVLink_heartbeat_message(M.MAV_TYPE_CAMERA, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3), (
            src,
            comp,
        )

    class Msg:
        def __init__(self, m, src):
            self.m, self.src = m, src

        def get_srcSystem(self):
            return self.src[0]

        def get_srcComponent(self):
            return self.src[1]

        def get_msgId(self):
            return self.m.id

        fieldnames = ()

    cam = Msg(*hb(1, 100))
    assert r.route(1, cam, 3)[0] == [0, 2]  # heard on link 1: out on 0 and 2
    r.learn(2, 1, 100)  # the same component now also heard on link 2 (a second path, an echo)
    assert r.route(1, cam, 3)[0] == [0]  # ... so its heartbeats no longer go to link 2


def test_companion_heartbeat_reaches_the_gcs_on_another_link(two_links):
    fake, gcs, comp = two_links()
    cam = Client(int(fake.urls[1].rsplit(":", 1)[1]), 1, 100, M.MAV_TYPE_CAMERA)
    for _ in range(3):
        cam.heartbeat()
        gcs.heartbeat()
        gcs.pump(0.2)
    assert gcs.of("HEARTBEAT", (1, 100)), "ArduPilot routes a companion component's heartbeat to the GCS"
    assert gcs.of("HEARTBEAT", (1, 1))
    cam.close()


def test_mavproxy_never_forwards_between_its_outputs():
    ap_port, out_a, out_b = free_udp_port(), free_udp_port(), free_udp_port()
    fake = FakeAutopilot(f"udpin:127.0.0.1:{ap_port}").start()
    proxy = FakeMavProxy(
        f"udpout:127.0.0.1:{ap_port}", [f"udpin:127.0.0.1:{out_a}", f"udpin:127.0.0.1:{out_b}"]
    ).start()
    a = Client(out_a, 1, 100, M.MAV_TYPE_CAMERA)  # the companion's camera on one output
    b = Client(out_b, 255, 190)  # the GCS on the other
    try:
        for _ in range(4):
            a.heartbeat()
            b.heartbeat()
            b.pump(0.25)
        assert b.of("HEARTBEAT", (1, 1)), "the GCS sees the autopilot through MAVProxy"
        assert not b.of("HEARTBEAT", (1, 100)), "... but never the companion on the other output"
        assert fake.received[("HEARTBEAT", 1, 100)] >= 1  # it went to the master only
    finally:
        proxy.stop()
        fake.stop()
        a.close()
        b.close()


def test_request_data_stream_overrides_set_message_interval(two_links):
    fake, gcs, comp = two_links()
    comp.conn.mav.command_long_send(1, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 30, 20000, 0, 0, 0, 0, 0)
    assert comp.wait("COMMAND_ACK", pred=lambda m: m.result == M.MAV_RESULT_ACCEPTED) is not None
    comp.got.clear()
    comp.pump(1.0)
    assert len(comp.of("ATTITUDE")) >= 40  # 50 Hz asked and delivered
    # A GCS-style REQUEST_DATA_STREAM on the same link (MAVProxy's ALL at 4 Hz) ...
    comp.conn.mav.request_data_stream_send(1, 1, M.MAV_DATA_STREAM_ALL, 4, 1)
    assert wait_for(lambda: fake.link_rate_hz(1, M.MAVLINK_MSG_ID_ATTITUDE) == 4.0, 2.0)
    comp.pump(0.3)
    comp.got.clear()
    comp.pump(2.0)
    n = len(comp.of("ATTITUDE"))
    assert 6 <= n <= 10, f"ATTITUDE at {n / 2:.1f} Hz after REQUEST_DATA_STREAM, no ACK, no warning"
    assert fake.link_rate_hz(0, M.MAVLINK_MSG_ID_ATTITUDE) == 50.0  # rates are per link


def test_adsb_vehicle_is_consumed_and_not_forwarded(two_links):
    fake, gcs, comp = two_links(params={"ADSB_TYPE": 1})
    gcs.pump(0.3)
    lat, lon = fake.sample_at(fake.boot_s())[1].lat_deg, fake.sample_at(fake.boot_s())[1].lon_deg
    for _ in range(10):
        comp.conn.mav.adsb_vehicle_send(
            0xE00001, int((lat + 0.001) * 1e7), int(lon * 1e7), 1, 100000, 0, 0, 0, b"DRN0001", 14, 0, 0x1F, 0
        )
        comp.conn.mav.adsb_vehicle_send(  # 20 km away: outside ADSB_LIST_RADIUS
            0xE00002, int((lat + 0.18) * 1e7), int(lon * 1e7), 1, 100000, 0, 0, 0, b"DRN0002", 14, 0, 0x1F, 0
        )
        gcs.pump(0.1)
    assert fake.received[("ADSB_VEHICLE", 1, 191)] == 20
    assert not gcs.of("ADSB_VEHICLE"), "ArduPilot does not forward ADSB_VEHICLE"
    assert set(fake.vehicle.adsb) == {0xE00001} and fake.vehicle.adsb_dropped_far == 10
    # Its own ADS-B stream re-sends the list, once a GCS asks for it (Copter's SRn_ADSB default is 0).
    gcs.conn.mav.request_data_stream_send(1, 1, M.MAV_DATA_STREAM_ALL, 4, 1)
    comp.conn.mav.adsb_vehicle_send(
        0xE00001, int((lat + 0.001) * 1e7), int(lon * 1e7), 1, 100000, 0, 0, 0, b"DRN0001", 14, 0, 0x1F, 0
    )
    assert gcs.wait("ADSB_VEHICLE", 2.0) is not None


def test_adsb_type_0_ignores_adsb_vehicle(two_links):
    fake, gcs, comp = two_links()
    comp.conn.mav.adsb_vehicle_send(1, 0, 0, 1, 0, 0, 0, 0, b"X", 14, 0, 0x1F, 0)
    assert wait_for(lambda: fake.vehicle.adsb_ignored == 1, 2.0)
    gcs.pump(0.3)
    assert not gcs.of("ADSB_VEHICLE") and not fake.vehicle.adsb


def test_obstacle_distance_3d_comes_out_as_distance_sensor_in_uint16_centimetres(two_links):
    fake, gcs, comp = two_links(params={"PRX1_TYPE": 2})
    for _ in range(10):
        ms = int(time.monotonic() * 1000) & 0xFFFFFFFF
        comp.conn.mav.obstacle_distance_3d_send(ms, 0, M.MAV_FRAME_BODY_FRD, 7, 120.0, 0.0, -5.0, 1.0, 2000.0)
        gcs.pump(0.1)
    ds = gcs.wait("DISTANCE_SENSOR", 2.0)
    assert ds is not None
    assert ds.max_distance == 3392, "2000 m as uint16 cm wraps to 33.92 m"
    assert ds.current_distance == int(120.104 * 100) and ds.orientation == 0
    assert ds.current_distance > ds.max_distance  # what QGC showed: current > max


def test_arming_is_refused_without_proximity_data(two_links):
    fake, gcs, comp = two_links(params={"PRX1_TYPE": 2})
    gcs.conn.mav.command_long_send(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    ack = gcs.wait("COMMAND_ACK", pred=lambda m: m.command == M.MAV_CMD_COMPONENT_ARM_DISARM)
    assert ack is not None and ack.result == M.MAV_RESULT_FAILED
    txt = gcs.wait("STATUSTEXT")
    assert txt is not None and "PRX1: No Data" in txt.text
    # Any OBSTACLE_DISTANCE_3D counts as data, even one beyond its own max (it only clears the sectors).
    comp.conn.mav.obstacle_distance_3d_send(1, 0, M.MAV_FRAME_BODY_FRD, 0, 0.0, 0.0, 0.0, 1.0, 600.0)
    assert wait_for(lambda: fake.vehicle.proximity_has_data(time.monotonic()), 2.0)
    gcs.got.clear()
    gcs.conn.mav.command_long_send(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    ack = gcs.wait("COMMAND_ACK", pred=lambda m: m.command == M.MAV_CMD_COMPONENT_ARM_DISARM)
    assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED and fake.vehicle.armed


def test_params_take_effect_after_a_reboot(two_links):
    fake, gcs, comp = two_links()
    gcs.conn.mav.param_set_send(1, 1, b"PRX1_TYPE", 2.0, M.MAV_PARAM_TYPE_REAL32)
    pv = gcs.wait("PARAM_VALUE")
    assert pv is not None and pv.param_value == 2.0
    assert fake.vehicle.params["PRX1_TYPE"] == 0  # stored, not active yet
    gcs.conn.mav.command_long_send(1, 1, M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 0, 1, 0, 0, 0, 0, 0, 0)
    assert wait_for(lambda: fake.reboots == 1, 2.0)
    assert fake.vehicle.params["PRX1_TYPE"] == 2


def test_a_gcs_can_fly_the_fake_take_off_and_yaw(two_links):
    fake, gcs, comp = two_links()
    gcs.pump(0.3)
    ack = gcs.command((1, 1), M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10.0)
    assert ack is not None and ack.result == M.MAV_RESULT_FAILED  # not armed
    assert gcs.command((1, 1), M.MAV_CMD_DO_SET_MODE, 1, 4).result == M.MAV_RESULT_ACCEPTED
    assert gcs.command((1, 1), M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    assert gcs.command((1, 1), M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 2.0).result == M.MAV_RESULT_ACCEPTED
    assert gcs.command((1, 1), M.MAV_CMD_CONDITION_YAW, 30, 60, 1, 1).result == M.MAV_RESULT_ACCEPTED
    gcs.got.clear()
    gcs.pump(1.2)
    last = gcs.of("ATTITUDE")[-1]
    replayed = fake.sample_at(last.time_boot_ms / 1000.0)[0].yaw
    # On top of the replay, the command turned the heading 30 deg (at 60 deg/s: done in 0.5 s).
    assert math.degrees(last.yaw - replayed) == pytest.approx(30.0, abs=0.5)
    assert gcs.of("HEARTBEAT", (1, 1))[-1].base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert fake.flight.alt_offset(time.monotonic()) == pytest.approx(2.0)
