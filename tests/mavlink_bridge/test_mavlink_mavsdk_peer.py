"""An independent MAVLink implementation (MAVSDK 4.1.0's libcmavsdk, ctypes) as the ground station."""

from __future__ import annotations

import json
import math
import threading
import time

import pytest

from app.sinks.base import RunContext
from app.sinks.mavlink_sink import build_mavlink_sink
from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.mav import mavlink2
from mavlink_bridge.testing import free_udp_port, make_result, make_track, wait_for
from perception.types import CameraIntrinsics

mavsdk = pytest.importorskip("mavsdk")
from mavsdk.plugins.mavlink_direct.mavlink_direct import MavlinkDirect, MavlinkMessage  # noqa: E402

W, H = 640, 480
BOX_A = (100.0, 120.0, 180.0, 160.0)
BOX_B = (400.0, 300.0, 440.0, 330.0)


def _loads(s: str) -> dict:
    return json.loads(s.replace(":nan", ":NaN").replace(":-nan", ":NaN"))


def _command(md, cmd: int, *params: float) -> int:
    p = list(params) + [0.0] * (7 - len(params))
    fields = {"target_system": 1, "target_component": 100, "command": cmd, "confirmation": 0}
    fields.update({f"param{i + 1}": float(v) for i, v in enumerate(p)})
    ack = md.send_command(
        MavlinkMessage(
            message_name="COMMAND_LONG",
            system_id=0,
            component_id=0,
            target_system_id=1,
            target_component_id=100,
            fields_json=json.dumps(fields),
        )
    )
    return int(_loads(ack.fields_json)["result"])


def test_mavsdk_decodes_heartbeats_tracking_status_and_drives_track_commands():
    port = free_udp_port()
    gcs = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
    assert gcs.add_any_connection(f"udpin://127.0.0.1:{port}") == mavsdk.ConnectionResult.SUCCESS
    cfg = MavlinkConfig(url=f"udpout:127.0.0.1:{port}", system_id=1, named_value_rate_hz=5.0)
    sink = build_mavlink_sink(cfg)
    got: list[tuple[str, int, int, dict]] = []
    lock = threading.Lock()

    def on_msg(m, _ud):
        with lock:
            got.append((m.message_name, m.system_id, m.component_id, _loads(m.fields_json)))

    def msgs(name, comp=None):
        with lock:
            return [g for g in got if g[0] == name and (comp is None or g[2] == comp)]

    stop = threading.Event()
    tracks = [make_track(1, BOX_A, score=0.95), make_track(2, BOX_B, label="bird", score=0.6)]

    def pipeline():
        k = 0
        while not stop.is_set():
            sink.write(make_result(tracks, W, H, t=k / 30.0, seq=k))
            k += 1
            time.sleep(1 / 30)

    th = threading.Thread(target=pipeline, daemon=True)
    try:
        sink.open(
            RunContext(
                out_dir=None, modality="rgb", intrinsics=CameraIntrinsics.from_hfov(W, H, 0.6), fps=30.0
            )
        )
        assert wait_for(lambda: gcs.system_count() > 0, 5.0)
        system = gcs.get_systems()[0]
        assert system.get_system_id() == 1
        md = MavlinkDirect(system)
        for name in (
            "HEARTBEAT",
            "CAMERA_TRACKING_IMAGE_STATUS",
            "CAMERA_INFORMATION",
            "NAMED_VALUE_FLOAT",
            "STATUSTEXT",
        ):
            md.subscribe_message(name, on_msg)
        th.start()
        assert wait_for(lambda: msgs("HEARTBEAT", 191) and msgs("HEARTBEAT", 100), 4.0)
        assert sorted(system.component_ids()) == [100, 191]
        hb191, hb100 = msgs("HEARTBEAT", 191)[-1][3], msgs("HEARTBEAT", 100)[-1][3]
        assert (
            hb191["type"] == mavlink2.MAV_TYPE_ONBOARD_CONTROLLER
            and hb100["type"] == mavlink2.MAV_TYPE_CAMERA
        )
        assert hb191["autopilot"] == hb100["autopilot"] == mavlink2.MAV_AUTOPILOT_INVALID

        # auto primary = the confirmed drone; its rectangle is its box over the frame size
        assert wait_for(lambda: msgs("CAMERA_TRACKING_IMAGE_STATUS", 100), 3.0)
        st = msgs("CAMERA_TRACKING_IMAGE_STATUS", 100)[-1][3]
        assert st["tracking_status"] & mavlink2.CAMERA_TRACKING_STATUS_FLAGS_ACTIVE
        rect = (st["rec_top_x"], st["rec_top_y"], st["rec_bottom_x"], st["rec_bottom_y"])
        assert rect == pytest.approx((BOX_A[0] / W, BOX_A[1] / H, BOX_A[2] / W, BOX_A[3] / H), abs=1e-6)
        assert st["point_x"] == pytest.approx((BOX_A[0] + BOX_A[2]) / 2 / W, abs=1e-6)

        # camera protocol v2: CAMERA_INFORMATION advertises tracking
        assert _command(md, mavlink2.MAV_CMD_REQUEST_MESSAGE, mavlink2.MAVLINK_MSG_ID_CAMERA_INFORMATION) == 0
        assert wait_for(lambda: msgs("CAMERA_INFORMATION", 100), 3.0)
        info = msgs("CAMERA_INFORMATION", 100)[-1][3]
        assert info["flags"] & 512 and info["flags"] & 1024 and not info["flags"] & 256
        assert (info["resolution_h"], info["resolution_v"]) == (W, H)

        # TRACK_POINT near the bird selects it
        px, py = (BOX_B[0] + BOX_B[2]) / 2 / W + 0.01, (BOX_B[1] + BOX_B[3]) / 2 / H
        assert _command(md, mavlink2.MAV_CMD_CAMERA_TRACK_POINT, px, py, 0.01) == mavlink2.MAV_RESULT_ACCEPTED
        n = len(msgs("CAMERA_TRACKING_IMAGE_STATUS", 100))

        def selected_b():
            m = msgs("CAMERA_TRACKING_IMAGE_STATUS", 100)[n:]
            return m and abs(m[-1][3]["rec_top_x"] - BOX_B[0] / W) < 1e-6

        assert wait_for(selected_b, 3.0)
        assert sink.status()["primary_target"] == 2

        # STOP: no primary any more -> IDLE
        assert _command(md, mavlink2.MAV_CMD_CAMERA_STOP_TRACKING) == mavlink2.MAV_RESULT_ACCEPTED
        n = len(msgs("CAMERA_TRACKING_IMAGE_STATUS", 100))
        assert wait_for(
            lambda: any(m[3]["tracking_status"] == 0 for m in msgs("CAMERA_TRACKING_IMAGE_STATUS", 100)[n:]),
            3.0,
        )
        assert sink.status()["primary_target"] is None

        # TRACK_RECTANGLE drawn around the drone selects it again; out-of-range coordinates are denied
        rect = (BOX_A[0] / W - 0.02, BOX_A[1] / H - 0.02, BOX_A[2] / W + 0.02, BOX_A[3] / H + 0.02)
        assert _command(md, mavlink2.MAV_CMD_CAMERA_TRACK_RECTANGLE, *rect) == mavlink2.MAV_RESULT_ACCEPTED
        assert wait_for(lambda: sink.status()["primary_target"] == 1, 3.0)
        assert _command(md, mavlink2.MAV_CMD_CAMERA_TRACK_POINT, 1.5, 0.5) == mavlink2.MAV_RESULT_DENIED
        assert sink.status()["primary_target"] == 1

        # telemetry for the GCS: drone alert once, fps / latency / track count
        assert wait_for(
            lambda: (
                {m[3]["name"] for m in msgs("NAMED_VALUE_FLOAT", 191)} >= {"EIS_FPS", "EIS_NTRK", "EIS_LATMS"}
            ),
            3.0,
        )
        nv = {m[3]["name"]: m[3]["value"] for m in msgs("NAMED_VALUE_FLOAT", 191)}
        assert nv["EIS_NTRK"] == 2 and nv["EIS_LATMS"] == pytest.approx(12.5) and 10 < nv["EIS_FPS"] < 40
        texts = [m[3]["text"] for m in msgs("STATUSTEXT", 191)]
        assert len(texts) == 1 and "drone" in texts[0] and "track 1" in texts[0]
    finally:
        stop.set()
        if th.is_alive():
            th.join(2)
        sink.close()
        gcs.destroy()


def test_mavsdk_sees_the_fake_autopilot_as_an_ardupilot_quad_and_reads_its_attitude():
    from mavsdk.plugins.telemetry.telemetry import Telemetry

    from sim_fixtures.fake_autopilot import FakeAutopilot

    port = free_udp_port()
    gcs = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
    gcs.add_any_connection(f"udpin://127.0.0.1:{port}")
    fake = FakeAutopilot(f"udpout:127.0.0.1:{port}").start()
    got = []
    try:
        ap = gcs.first_autopilot(3.0)
        assert ap is not None and ap.get_system_id() == 1
        assert ap.autopilot_type().name == "ARDUPILOT" and ap.vehicle_type().name in (
            "QUADROTOR",
            "MULTICOPTER",
        )
        tel = Telemetry(ap)
        tel.subscribe_attitude_euler(lambda e, _ud=None: got.append((e.roll_deg, e.pitch_deg, e.yaw_deg)))
        assert wait_for(lambda: len(got) > 10, 3.0)
        recent = got[-5:]  # before the snapshot of what was sent: each of these was sent before it
        sent = list(fake.sent_attitudes)
        for r, p, y in recent:
            assert any(
                abs(math.radians(r) - s.roll) < 1e-5
                and abs(math.radians(p) - s.pitch) < 1e-5
                and abs(math.radians(y) - s.yaw) < 1e-5
                for s in sent
            )
    finally:
        fake.stop()
        gcs.destroy()
