"""QGC finds and plays the stream by itself: a pymavlink ground-station stand-in asks the camera what
QGC asks, in QGC's order (CameraDiscoveryStateMachine, then VehicleCameraControl), and plays the uri it
is given with a real decoder. Then the stream's faults: no receiver, a bad host, an encoder failure,
a size change mid-stream, odd frame sizes."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

from app.sinks.base import RunContext
from app.sinks.ground_config import StreamConfig
from app.sinks.h264 import EncoderSettings, H264Encoder
from app.sinks.mavlink_sink import build_mavlink_sink
from app.sinks.stream_sink import StreamError, StreamSink, build_stream_sink
from bench.rtp_receiver import RtpReceiver, free_rtp_port
from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.mav import connect
from mavlink_bridge.mav import mavlink2 as M
from mavlink_bridge.testing import free_udp_port, make_result, make_track, wait_for
from perception.types import CameraIntrinsics

W, H = 320, 240
HFOV = 0.6


def _ctx(w=W, h=H, fps=20.0):
    return RunContext(
        out_dir=None,
        modality="rgb",
        intrinsics=CameraIntrinsics.from_hfov(w, h, HFOV),
        fps=fps,
        simulated=True,
    )


def _request(peer, cmd, *params):
    p = list(params) + [0.0] * (7 - len(params))
    peer.mav.command_long_send(1, 100, cmd, 0, *p)


def _await(peer, mtype, timeout=2.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        m = peer.recv_match(type=[mtype, "COMMAND_ACK"], blocking=True, timeout=0.1)
        if m is not None and m.get_type() == mtype:
            return m
    raise AssertionError(f"no {mtype}")


def test_a_gcs_asking_like_qgc_gets_an_h264_rtp_stream_it_can_play():
    mav_port, rtp_port = free_udp_port(), free_rtp_port()
    peer = connect(f"udpin:127.0.0.1:{mav_port}", 255, 190)
    mav = build_mavlink_sink(MavlinkConfig(url=f"udpout:127.0.0.1:{mav_port}", system_id=1))
    stream = build_stream_sink(StreamConfig(enabled=True, port=rtp_port, pace=False), live=True)
    mav.bridge.camera.set_stream(lambda: stream.inner.advert(thermal=False))
    stop = threading.Event()
    tr = [make_track(1, (100, 80, 140, 110))]

    def feed():
        k = 0
        while not stop.is_set():
            stream.write(make_result(tr, W, H, t=k / 20, seq=k))
            mav.write(make_result(tr, W, H, t=k / 20, seq=k))
            k += 1
            time.sleep(0.05)

    feeder = threading.Thread(target=feed, daemon=True)
    rx = None
    try:
        stream.open(_ctx())
        mav.open(_ctx())
        feeder.start()
        assert wait_for(
            lambda: peer.recv_match(type="HEARTBEAT", blocking=True, timeout=0.1) is not None, 3.0
        )
        # CameraDiscoveryStateMachine: REQUEST_MESSAGE first, the legacy command on its retry.
        _request(peer, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_CAMERA_INFORMATION)
        info = _await(peer, "CAMERA_INFORMATION")
        _request(peer, M.MAV_CMD_REQUEST_CAMERA_INFORMATION, 1)
        assert _await(peer, "CAMERA_INFORMATION").flags == info.flags
        assert info.flags & M.CAMERA_CAP_FLAGS_HAS_VIDEO_STREAM
        assert (
            info.flags & M.CAMERA_CAP_FLAGS_HAS_TRACKING_POINT
            and info.flags & M.CAMERA_CAP_FLAGS_HAS_TRACKING_RECTANGLE
        )
        # Focal length and sensor size agree with the intrinsics: f / sensor width = fx / width.
        fx = (W / 2) / math.tan(HFOV / 2)
        assert info.focal_length > 0 and info.sensor_size_h > 0 and info.sensor_size_v > 0
        assert info.focal_length / info.sensor_size_h == pytest.approx(fx / W, rel=1e-4)
        assert info.sensor_size_h / info.sensor_size_v == pytest.approx(W / H, rel=1e-4)
        # VehicleCameraControl: settings at 0.5 s, streams (id 0 = all) at 1 s, both ways.
        _request(peer, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_CAMERA_SETTINGS)
        _await(peer, "CAMERA_SETTINGS")
        _request(peer, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_VIDEO_STREAM_INFORMATION, 0)
        vs = _await(peer, "VIDEO_STREAM_INFORMATION")
        _request(peer, M.MAV_CMD_REQUEST_VIDEO_STREAM_INFORMATION, 0)
        assert _await(peer, "VIDEO_STREAM_INFORMATION").uri == vs.uri
        _request(peer, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_CAMERA_CAPTURE_STATUS)
        _await(peer, "CAMERA_CAPTURE_STATUS")
        _request(peer, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_STORAGE_INFORMATION)
        _await(peer, "STORAGE_INFORMATION")
        _request(peer, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_VIDEO_STREAM_STATUS, vs.stream_id)
        status = _await(peer, "VIDEO_STREAM_STATUS")
        _request(peer, M.MAV_CMD_REQUEST_VIDEO_STREAM_STATUS, vs.stream_id)
        _await(peer, "VIDEO_STREAM_STATUS")

        assert (vs.stream_id, vs.count) == (1, 1)
        assert vs.type == M.VIDEO_STREAM_TYPE_RTPUDP and vs.encoding == M.VIDEO_STREAM_ENCODING_H264
        assert vs.uri == str(rtp_port)  # QGC: udp://0.0.0.0:<uri>
        assert (vs.resolution_h, vs.resolution_v, vs.framerate) == (W, H, 20.0)
        assert vs.bitrate == 2_000_000 and vs.hfov == round(math.degrees(HFOV))
        assert (
            vs.flags & M.VIDEO_STREAM_STATUS_FLAGS_RUNNING
            and not vs.flags & M.VIDEO_STREAM_STATUS_FLAGS_THERMAL
        )
        assert status.flags == vs.flags and status.resolution_h == W

        # Play what was advertised, joining mid-stream as QGC does: a keyframe within a second.
        rx = RtpReceiver(vs.uri, idle_timeout_s=2.0).start()
        assert wait_for(lambda: len(rx.frames) >= 20, 10.0)  # a second of video after the next keyframe

        # TRACK_POINT: the status reports POINT mode, not RECTANGLE.
        peer.mav.command_long_send(1, 100, M.MAV_CMD_CAMERA_TRACK_POINT, 0, 0.37, 0.4, 0, 0, 0, 0, 0)
        end, mode = time.monotonic() + 2.0, None
        while time.monotonic() < end and mode != M.CAMERA_TRACKING_MODE_POINT:
            m = peer.recv_match(type="CAMERA_TRACKING_IMAGE_STATUS", blocking=True, timeout=0.1)
            mode = m.tracking_mode if m is not None and m.tracking_status else mode
        assert mode == M.CAMERA_TRACKING_MODE_POINT
    finally:
        stop.set()
        feeder.join(2)
        frames = rx.stop() if rx is not None else []
        stream.close()
        mav.close()
        peer.close()
    assert rx.error is None
    assert len(frames) >= 20 and (frames[0].width, frames[0].height) == (W, H)


def test_no_receiver_is_no_error_and_no_log_flood(caplog):
    sink = StreamSink(StreamConfig(enabled=True, port=free_rtp_port()))
    sink.open(_ctx())
    for k in range(40):
        sink.write(make_result([], W, H, t=k / 20, seq=k))
    sink.close()
    rep = sink.report()
    assert rep["failure"] is None and rep["frames_sent"] == 40 and rep["packets"] >= 40
    assert len([r for r in caplog.records if "stream" in r.getMessage() and r.levelname == "WARNING"]) <= 1


def test_an_unresolvable_host_ends_the_stream_once_and_not_the_run():
    sink = build_stream_sink(StreamConfig(enabled=True, host="no-such-host.invalid", port=5600), live=True)
    sink.open(_ctx())
    for k in range(5):
        sink.write(make_result([], W, H, t=k / 20, seq=k))  # never raises into the pipeline
    sink.close()
    assert sink.errors == 1 and "no-such-host.invalid" in sink.first_error
    assert sink.inner.frames_skipped + sink.dropped == 5 and sink.inner.advert().running is False


def test_an_encoder_failure_is_named_and_the_frames_after_it_are_skipped(monkeypatch):
    sink = StreamSink(StreamConfig(enabled=True, port=free_rtp_port()))
    sink.open(_ctx())
    sink.write(make_result([], W, H, t=0.0))

    def broken(*a, **k):
        raise RuntimeError("libx264 gave up")

    monkeypatch.setattr(sink.encoder, "encode", broken)
    with pytest.raises(StreamError, match="libx264 gave up"):
        sink.write(make_result([], W, H, t=0.05, seq=1))
    sink.write(make_result([], W, H, t=0.10, seq=2))  # no second raise
    sink.close()
    assert sink.report()["failure"].startswith("encoder failed") and sink.frames_skipped == 1


def test_a_size_change_restarts_the_encoder_on_a_keyframe_and_the_receiver_follows():
    port = free_rtp_port()
    rx = RtpReceiver(port, idle_timeout_s=1.5).start()
    sink = StreamSink(StreamConfig(enabled=True, port=port))
    sink.open(_ctx())
    for k in range(30):
        w, h = (W, H) if k < 15 else (480, 272)
        sink.write(make_result([], w, h, t=k / 20, seq=k))
        time.sleep(0.01)
    sink.close()
    frames = rx.wait_idle(10)
    assert rx.error is None
    assert sink.encoder.restarts == 1 and sink.keyframes >= 2
    sizes = [(f.width, f.height) for f in frames]
    assert sizes[0] == (W, H) and sizes[-1] == (480, 272) and len(frames) >= 28


def test_odd_frame_sizes_are_padded_to_even_and_keep_their_pixels():
    enc = H264Encoder(EncoderSettings(fps=20))
    img = np.zeros((121, 161, 3), np.uint8)
    img[40:60, 50:90] = (0, 0, 255)
    out = enc.encode(img, 0)
    assert out and (out[0].width, out[0].height) == (162, 122) and out[0].keyframe
    import av

    dec = av.CodecContext.create("h264", "r")
    pic = dec.decode(av.Packet(out[0].data))[0].to_ndarray(format="bgr24")
    assert pic.shape == (122, 162, 3)
    assert pic[45:55, 60:80, 2].mean() > 200 and pic[45:55, 60:80, 0].mean() < 60  # the red block, in place


def test_a_foxglove_port_in_use_leaves_the_record_and_names_the_failure(tmp_path):
    import socket

    from app.sinks.foxglove_sink import build_foxglove_sinks
    from app.sinks.ground_config import FoxgloveConfig

    blocker = socket.socket()
    blocker.bind(("127.0.0.1", 0))
    blocker.listen()
    port = blocker.getsockname()[1]
    try:
        (sink,) = build_foxglove_sinks(FoxgloveConfig(websocket=True, port=port), tmp_path, live=False)
        ctx = _ctx()
        ctx.out_dir = tmp_path
        sink.open(ctx)
        for k in range(3):
            sink.write(make_result([], W, H, t=k / 20, seq=k))
        sink.close()
    finally:
        blocker.close()
    assert sink.errors == 1 and str(port) in sink.first_error
    assert sink.inner.frames == 3 and (tmp_path / "run.mcap").stat().st_size > 0


def test_a_paced_stream_sends_at_the_source_rate_and_blocks_the_offline_pipeline():
    sink = build_stream_sink(StreamConfig(enabled=True, port=free_rtp_port(), pace="auto"), live=False)
    assert sink.policy == "block" and sink.inner.pace
    sink.open(_ctx(fps=20.0))
    t0 = time.perf_counter()
    for k in range(12):
        sink.write(make_result([], W, H, t=k / 20, seq=k))
    sink.close()
    assert time.perf_counter() - t0 >= 0.5  # 12 frames at 20 fps: 0.55 s of video
    assert sink.inner.frames_sent == 12 and sink.dropped == 0
    live = build_stream_sink(StreamConfig(enabled=True), live=True)
    assert live.policy == "drop_oldest" and not live.inner.pace


def test_the_stream_is_on_for_live_and_sim_off_for_files_and_the_flags_win(monkeypatch):
    from app.cli import build_parser
    from app.commands.run import cli_overrides
    from app.config import load_app_config
    from app.sinks.ground_config import NO_STREAM_ENV
    from app.sinks.stream_sink import stream_hint, stream_wanted

    monkeypatch.delenv(NO_STREAM_ENV, raising=False)
    auto = StreamConfig()
    assert stream_wanted(auto, live=True, simulated=False) and stream_wanted(auto, live=False, simulated=True)
    assert not stream_wanted(auto, live=False, simulated=False)  # a video file: opt-in
    assert "5600" in stream_hint(auto, "sim:M2") and stream_hint(auto, "clip.mp4") is None

    def cfg(*argv):
        return load_app_config(overrides=cli_overrides(build_parser().parse_args(["run", *argv])))

    assert cfg("--stream").stream.enabled is True and cfg("--no-stream").stream.enabled is False
    assert stream_wanted(cfg("--stream", "--source", "clip.mp4").stream, live=False, simulated=False)
    assert not stream_wanted(cfg("--no-stream").stream, live=True, simulated=True)
    assert cfg("--foxglove", "--no-mcap").foxglove.model_dump(include={"websocket", "mcap"}) == {
        "websocket": True,
        "mcap": False,
    }
    monkeypatch.setenv(NO_STREAM_ENV, "1")  # what the test suite sets: auto is off, an explicit on is on
    assert not stream_wanted(auto, live=True, simulated=True)
    assert stream_wanted(StreamConfig(enabled=True), live=False, simulated=False)


def test_bad_ground_station_keys_get_one_error_naming_the_key():
    from app.config import load_app_config
    from app.errors import ConfigError

    for over, key in (
        ({"stream": {"port": 70000}}, "stream.port"),
        ({"stream": {"keyframe_interval_s": 0}}, "stream.keyframe_interval_s"),
        ({"foxglove": {"mcap_name": "../elsewhere.mcap"}}, "foxglove.mcap_name"),
        ({"stream": {"bitrat_kbps": 1000}}, "stream.bitrat_kbps"),
    ):
        with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
            load_app_config(overrides=over)


def test_an_ir_camera_advertises_a_thermal_stream():
    from mavlink_bridge.camera import CameraInfo

    sink = StreamSink(StreamConfig(enabled=True, port=free_rtp_port()))
    cam = CameraInfo(MavlinkConfig(url="udpin:127.0.0.1:1"))
    cam.set_video(W, H, 20.0, HFOV)
    cam.set_stream(lambda: sink.advert(thermal=True))
    vs = cam.message(M.MAVLINK_MSG_ID_VIDEO_STREAM_INFORMATION, 0)
    assert vs.flags & M.VIDEO_STREAM_STATUS_FLAGS_THERMAL and vs.flags & M.VIDEO_STREAM_STATUS_FLAGS_RUNNING
    cam.set_stream(None)  # no stream and no video_stream_url: nothing advertised
    assert cam.message(M.MAVLINK_MSG_ID_VIDEO_STREAM_INFORMATION, 0) is None
    assert not cam.flags & M.CAMERA_CAP_FLAGS_HAS_VIDEO_STREAM


def test_an_encoder_failure_reaches_the_run_summary_warnings(monkeypatch):
    from app.runtime.build import sink_errors
    from app.sinks import h264

    def broken(self, *a, **k):
        raise RuntimeError("x264 out of memory")

    monkeypatch.setattr(h264.H264Encoder, "encode", broken)
    sink = build_stream_sink(StreamConfig(enabled=True, port=free_rtp_port(), pace=True), live=False)
    sink.open(_ctx())
    for k in range(5):
        sink.write(make_result([], W, H, t=k / 20, seq=k))
    sink.close()
    (msg,) = sink_errors([sink]).values()
    assert "encoder failed" in msg and "x264 out of memory" in msg and "more failures" not in msg
    assert sink.inner.frames_skipped == 4 and sink.inner.frames_sent == 0
