"""The MAVLink sink: never blocks, opt-in outputs, camera answers, config, latency benchmark."""

from __future__ import annotations

import time

import pytest

from app.config_loading import validate
from app.errors import ConfigError
from app.sinks.base import RunContext, Sink
from app.sinks.mavlink_sink import MavlinkSink, build_mavlink_sink
from mavlink_bridge.bridge import MavlinkBridge
from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.mav import connect
from mavlink_bridge.mav import mavlink2 as M
from mavlink_bridge.testing import free_udp_port, make_result, make_track, wait_for
from perception.types import Bearing, CameraIntrinsics, GeoPoint, RangeEstimate

W, H = 320, 240


def _ctx(simulated=True):
    return RunContext(
        out_dir=None,
        modality="rgb",
        intrinsics=CameraIntrinsics.from_hfov(W, H, 0.6),
        fps=20.0,
        simulated=simulated,
    )


def _collect(peer, seconds: float) -> list:
    out, end = [], time.monotonic() + seconds
    while time.monotonic() < end:
        m = peer.recv_match(blocking=True, timeout=0.05)
        if m is not None and m.get_type() != "BAD_DATA":
            out.append(m)
    return out


def test_config_validation_names_the_key():
    assert build_mavlink_sink(MavlinkConfig()) is None  # url None: disabled
    with pytest.raises(ConfigError, match="mavlink.yaml: send_adbs: Extra inputs"):
        validate({"url": "udpin:127.0.0.1:14551", "send_adbs": True}, MavlinkConfig, "mavlink.yaml")
    with pytest.raises(ConfigError, match="url"):
        validate({"url": "udpin:14551"}, MavlinkConfig, "cfg")
    with pytest.raises(ConfigError, match="camera_component_id"):
        validate({"camera_component_id": 191}, MavlinkConfig, "cfg")


def test_write_never_blocks_and_drops_oldest():
    # Bridge thread not running: nothing drains the queue, the caller must still never wait.
    sink = MavlinkSink(
        MavlinkBridge(
            MavlinkConfig(url=f"udpout:127.0.0.1:{free_udp_port()}", system_id=1, output_queue_size=4)
        )
    )
    assert isinstance(sink, Sink)
    r = make_result([make_track(i, (i, i, i + 10, i + 10)) for i in range(20)], W, H)
    t0 = time.perf_counter()
    for _ in range(500):
        sink.write(r)
    assert time.perf_counter() - t0 < 1.0
    c = sink.bridge.counters
    assert c["frames_in"] == 500 and c["frames_dropped"] == 496 and sink.bridge.pending_frames() == 4


def test_opt_in_adsb_obstacle_and_rate_limited_statustext():
    port = free_udp_port()
    peer = connect(f"udpin:127.0.0.1:{port}", 255, 190)
    cfg = MavlinkConfig(
        url=f"udpout:127.0.0.1:{port}",
        system_id=7,
        send_adsb=True,
        send_obstacle_distance_3d=True,
        adsb_rate_hz=4.0,
        statustext_min_interval_s=30.0,
    )
    sink = build_mavlink_sink(cfg)
    tracks = [
        make_track(
            i,
            (10 * i, 10, 10 * i + 8, 18),
            bearing=Bearing(0, 0, 0.1 * i, 0.05),
            range=RangeEstimate(50.0 + i, 5.0, "drone"),
            geo=GeoPoint(47.0 + 1e-4 * i, 8.0, 600.0),
        )
        for i in range(1, 4)
    ]
    try:
        sink.open(_ctx(simulated=True))
        t_end = time.monotonic() + 1.0
        k = 0
        got = []
        while time.monotonic() < t_end:
            sink.write(make_result(tracks, W, H, t=k / 20, seq=k))
            k += 1
            got += _collect(peer, 0.05)
        got += _collect(peer, 0.2)
    finally:
        sink.close()
        peer.close()
    obst = [m for m in got if m.get_type() == "OBSTACLE_DISTANCE_3D"]
    adsb = [m for m in got if m.get_type() == "ADSB_VEHICLE"]
    text = [m for m in got if m.get_type() == "STATUSTEXT"]
    assert all((m.get_srcSystem(), m.get_srcComponent()) == (7, 191) for m in obst + adsb + text)
    assert len(obst) >= 3 * (k - 2)  # every frame, every ranged target
    o = [m for m in obst if m.obstacle_id == 2][-1]
    assert o.frame == M.MAV_FRAME_BODY_FRD and o.x == pytest.approx(52 * 0.99875 * 0.98007, rel=1e-3)
    assert {m.callsign for m in adsb} == {"DRN0001", "DRN0002", "DRN0003"}
    assert 3 * 2 <= len(adsb) <= 3 * 6  # 4 Hz per target over ~1 s
    assert all(m.flags & M.ADSB_FLAGS_SIMULATED and m.emitter_type == M.ADSB_EMITTER_TYPE_UAV for m in adsb)
    assert len(text) == 1 and "track 1" in text[0].text  # 3 new drones, 30 s limit: one alert


def test_outputs_are_opt_in_and_camera_requests_are_answered():
    port = free_udp_port()
    peer = connect(f"udpin:127.0.0.1:{port}", 255, 190)
    cfg = MavlinkConfig(
        url=f"udpout:127.0.0.1:{port}", system_id=1, video_stream_url="rtsp://127.0.0.1:8554/cam"
    )
    sink = build_mavlink_sink(cfg)
    tr = [
        make_track(
            1,
            (10, 10, 20, 20),
            bearing=Bearing(0, 0, 0, 0),
            range=RangeEstimate(50, 5, "drone"),
            geo=GeoPoint(47.0, 8.0, 600.0),
        )
    ]
    try:
        sink.open(_ctx())
        for k in range(10):
            sink.write(make_result(tr, W, H, t=k / 20, seq=k))
            time.sleep(0.02)
        assert wait_for(
            lambda: peer.recv_match(type="HEARTBEAT", blocking=True, timeout=0.1) is not None, 3.0
        )
        for mid in (M.MAVLINK_MSG_ID_CAMERA_INFORMATION, M.MAVLINK_MSG_ID_VIDEO_STREAM_INFORMATION, 12345):
            peer.mav.command_long_send(1, 100, M.MAV_CMD_REQUEST_MESSAGE, 0, mid, 0, 0, 0, 0, 0, 0)
        peer.mav.command_long_send(1, 191, M.MAV_CMD_DO_SET_MODE, 0, 0, 0, 0, 0, 0, 0, 0)
        got = _collect(peer, 0.6)
    finally:
        sink.close()
        peer.close()
    types = {m.get_type() for m in got}
    assert "ADSB_VEHICLE" not in types and "OBSTACLE_DISTANCE_3D" not in types
    acks = [(m.command, m.result, m.get_srcComponent()) for m in got if m.get_type() == "COMMAND_ACK"]
    assert acks.count((M.MAV_CMD_REQUEST_MESSAGE, M.MAV_RESULT_ACCEPTED, 100)) == 2
    assert (M.MAV_CMD_REQUEST_MESSAGE, M.MAV_RESULT_UNSUPPORTED, 100) in acks
    assert (M.MAV_CMD_DO_SET_MODE, M.MAV_RESULT_UNSUPPORTED, 191) in acks  # answered, never left hanging
    info = next(m for m in got if m.get_type() == "CAMERA_INFORMATION")
    assert (
        info.flags & M.CAMERA_CAP_FLAGS_HAS_VIDEO_STREAM
        and info.flags & M.CAMERA_CAP_FLAGS_HAS_TRACKING_POINT
    )
    assert bytes(info.vendor_name).rstrip(b"\0") == b"EyeInSky" and info.resolution_h == W
    vs = next(m for m in got if m.get_type() == "VIDEO_STREAM_INFORMATION")
    assert vs.uri == "rtsp://127.0.0.1:8554/cam" and vs.type == M.VIDEO_STREAM_TYPE_RTSP and vs.hfov == 34


def test_unencodable_frame_values_drop_that_output_not_the_link():
    port = free_udp_port()
    peer = connect(f"udpin:127.0.0.1:{port}", 255, 190)
    cfg = MavlinkConfig(
        url=f"udpout:127.0.0.1:{port}", system_id=1, send_adsb=True, send_obstacle_distance_3d=True
    )
    sink = build_mavlink_sink(cfg)
    nan = float("nan")
    bad = [
        make_track(
            1,
            (10, 10, 20, 20),
            geo=GeoPoint(nan, 8.0, 600.0),
            bearing=Bearing(0, 0, nan, 0),
            range=RangeEstimate(50.0, 5.0, "drone"),
        ),
        # altitude overflows int32 mm
        make_track(
            2, (30, 10, 40, 20), geo=GeoPoint(47.0, 8.0, 1e12), range=RangeEstimate(50.0, 5.0, "drone")
        ),
    ]
    good = [
        make_track(
            3, (50, 10, 60, 20), geo=GeoPoint(47.0, 8.0, 600.0), range=RangeEstimate(50.0, 5.0, "drone")
        )
    ]
    try:
        sink.open(_ctx())
        sink.write(make_result(bad, W, H, t=0.0))
        sink.write(make_result(good, W, H, t=0.05, seq=1))
        got = _collect(peer, 0.5)
    finally:
        sink.close()
        peer.close()
    c = sink.bridge.counters
    assert c["frame_errors"] == 1 and c["frames_sent"] == 1 and c["connects"] == 1
    adsb = [m for m in got if m.get_type() == "ADSB_VEHICLE"]
    assert [m.callsign for m in adsb] == ["DRN0003"]
    assert not [m for m in got if m.get_type() == "OBSTACLE_DISTANCE_3D"]
