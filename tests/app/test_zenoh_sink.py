"""ZenohSink in one process: queue behaviour, snapshots, degraded mode, queryables and video.

All sessions use explicit tcp/127.0.0.1 endpoints and no multicast scouting.
"""

from __future__ import annotations

import json
import logging
import socket
import threading
import time

import cv2
import numpy as np
import pytest
import zenoh

from app.errors import ConfigError
from app.sinks.base import RunContext, Sink
from app.sinks.schemas import validation_errors
from app.sinks.zenoh_config import ZenohConfig, session_config
from app.sinks.zenoh_sink import ZenohSink, one_line_error
from bench.sink_latency import synthetic_result


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def ctx(**kw) -> RunContext:
    return RunContext(out_dir=None, modality="rgb", intrinsics=None, fps=30.0, config={"k": [1, 2]}, **kw)


def wait_for(pred, timeout=5.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.02)
    return pred()


@pytest.fixture
def vehicle_port():
    return free_port()


@pytest.fixture
def ground(vehicle_port):
    s = zenoh.open(session_config("peer", [f"tcp/127.0.0.1:{vehicle_port}"], [], False))
    yield s
    s.close()


def test_sink_satisfies_protocol():
    assert isinstance(ZenohSink(ZenohConfig(enabled=True)), Sink)


def test_full_queue_drops_oldest_and_counts(vehicle_port):
    sink = ZenohSink(ZenohConfig(enabled=True, listen=[f"tcp/127.0.0.1:{vehicle_port}"], queue_size=8))
    sink.open(ctx())
    gate, busy = threading.Event(), threading.Event()
    real_publish = sink._publish
    published_frames: list[int] = []

    def stuck_publish(item):
        busy.set()
        gate.wait(10)
        if item[0] == "frame":
            published_frames.append(item[1].frame.seq)
        real_publish(item)

    sink._publish = stuck_publish
    try:
        sink.write(synthetic_result(0, 3))  # enqueues the frame and the first status
        assert busy.wait(5)
        t0 = time.perf_counter()
        for i in range(1, 31):
            sink.write(synthetic_result(i, 3))
        assert time.perf_counter() - t0 < 1.0  # a stuck publisher never blocks write()
        # in flight: frame 0; queued then: status + frames 1..30 = 31 items into 8 slots
        assert sink.queue_dropped == 31 - 8
    finally:
        gate.set()
        sink.close()
    assert published_frames[0] == 0
    assert published_frames[1:] == list(range(23, 31))  # the newest survive


def test_payload_is_a_snapshot_of_write_time(vehicle_port):
    sink = ZenohSink(ZenohConfig(enabled=True, listen=[f"tcp/127.0.0.1:{vehicle_port}"]))
    sink.open(ctx())
    gate = threading.Event()
    real_publish = sink._publish
    sink._publish = lambda item: (gate.wait(10), real_publish(item))
    r = synthetic_result(5, 2)
    box0 = [float(v) for v in r.tracks[0].box]
    sink.write(r)
    r.tracks[0].box[:] = 0.0  # the tracker updating its objects in place after write()
    r.tracks[0].class_scores["drone"] = 0.99
    gate.set()
    assert wait_for(lambda: sink._latest_tracks is not None)
    sink.close()
    latest = json.loads(sink._latest_tracks)
    assert latest["tracks"][0]["box"] == pytest.approx(box0, abs=0.01)
    assert latest["tracks"][0]["class_scores"]["drone"] == 0.25


def test_tracks_message_is_frame_result_to_dict(vehicle_port):
    from perception.serialize import frame_result_to_dict

    r = synthetic_result(11, 5)
    for include in (False, True):
        cfg = ZenohConfig(
            enabled=True, listen=[f"tcp/127.0.0.1:{vehicle_port}"], tracks_include_detections=include
        )
        sink = ZenohSink(cfg)
        sink.open(ctx())
        sink.write(r)
        assert wait_for(lambda s=sink: s._latest_tracks is not None)
        sink.close()
        expected = json.loads(json.dumps(frame_result_to_dict(r, include_detections=include)))
        assert json.loads(sink._latest_tracks) == expected


def test_port_in_use_degrades_with_one_line_warning(caplog):
    with socket.socket() as blocker:
        blocker.bind(("127.0.0.1", 0))
        blocker.listen(1)
        port = blocker.getsockname()[1]
        sink = ZenohSink(ZenohConfig(enabled=True, listen=[f"tcp/127.0.0.1:{port}"]))
        with caplog.at_level(logging.WARNING, logger="app.sinks.zenoh_sink"):
            sink.open(ctx())
        assert not sink.active and "Address already in use" in sink.degraded_reason
        warn = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
        assert len(warn) == 1 and "\n" not in warn[0] and " at /" not in warn[0]
        results = [synthetic_result(i, 20) for i in range(50)]
        t0 = time.perf_counter()
        for r in results:
            sink.write(r)
        assert time.perf_counter() - t0 < 0.05  # degraded write is a no-op
        assert sink.frames == 0
        sink.close()


def test_client_without_router_degrades_or_raises_when_required():
    port = free_port()  # nothing listens there
    cfg = dict(enabled=True, mode="client", connect=[f"tcp/127.0.0.1:{port}"], listen=[])
    sink = ZenohSink(ZenohConfig(**cfg))
    sink.open(ctx())
    assert not sink.active and "Unable to connect" in sink.degraded_reason
    sink.write(synthetic_result(0, 1))
    sink.close()
    with pytest.raises(ConfigError) as exc:
        ZenohSink(ZenohConfig(**cfg, required=True)).open(ctx())
    assert str(exc.value).startswith("zenoh: cannot open session") and "\n" not in str(exc.value)


def test_one_line_error_strips_rust_locations():
    exc = zenoh.ZError("Unable to connect to any of [x]!  at /root/.cargo/git/x.rs:447.\nmore")
    assert one_line_error(exc) == "Unable to connect to any of [x]!"


def test_queryables_answer_latest_tracks_and_config(vehicle_port, ground):
    sink = ZenohSink(ZenohConfig(enabled=True, listen=[f"tcp/127.0.0.1:{vehicle_port}"]))
    sink.open(ctx(vehicle="uav9"))
    try:
        assert wait_for(lambda: bool(ground.info.peers_zid()))
        time.sleep(0.2)  # the queryable declarations travel after the link is up
        replies = list(ground.get("eyeinsky/uav9/tracks/latest", timeout=2))
        assert len(replies) == 1 and replies[0].err is not None  # nothing published yet: an error reply
        for i in range(3):
            sink.write(synthetic_result(i, 4))
        assert wait_for(
            lambda: sink._latest_tracks is not None and json.loads(sink._latest_tracks)["frame"] == 2
        )
        [reply] = list(ground.get("eyeinsky/uav9/tracks/latest", timeout=2))
        latest = json.loads(reply.ok.payload.to_bytes())
        assert latest["frame"] == 2 and len(latest["tracks"]) == 4
        assert validation_errors("tracks", latest) == []
        [reply] = list(ground.get("eyeinsky/*/config", timeout=2))
        assert json.loads(reply.ok.payload.to_bytes()) == {"k": [1, 2]}
        assert str(reply.ok.encoding).startswith("application/json")
    finally:
        sink.close()


def test_video_is_rate_limited_annotated_jpeg(vehicle_port, ground):
    got: list[bytes] = []
    sub = ground.declare_subscriber("eyeinsky/uav1/video", lambda s: got.append(s.payload.to_bytes()))
    cfg = ZenohConfig(
        enabled=True,
        listen=[f"tcp/127.0.0.1:{vehicle_port}"],
        video=True,
        video_max_fps=4.0,
        video_max_width=320,
    )
    sink = ZenohSink(cfg)
    sink.open(ctx())
    assert wait_for(lambda: bool(ground.info.peers_zid()))
    time.sleep(0.3)
    image = np.full((480, 640, 3), 128, np.uint8)
    t0 = time.monotonic()
    n = 0
    while time.monotonic() - t0 < 1.0:
        sink.write(synthetic_result(n, 3, image=image))
        n += 1
        time.sleep(0.01)
    sink.close()
    assert wait_for(lambda: len(got) >= 4, 2.0)
    sub.undeclare()
    assert n > 20 and 4 <= len(got) <= 6  # ~4 per second, not one per frame
    img = cv2.imdecode(np.frombuffer(got[-1], np.uint8), cv2.IMREAD_COLOR)
    assert img.shape == (240, 320, 3)  # downscaled to video_max_width
    # boxes are drawn: some pixels differ clearly from the flat grey background
    assert (np.abs(img.astype(int) - 128).max(axis=2) > 60).sum() > 50


def test_client_vehicle_through_a_router():
    port = free_port()
    router = zenoh.open(session_config("router", [], [f"tcp/127.0.0.1:{port}"], False))
    ep = [f"tcp/127.0.0.1:{port}"]
    ground = zenoh.open(session_config("client", ep, [], False))
    got: list[dict] = []
    sub = ground.declare_subscriber(
        "eyeinsky/uav1/tracks", lambda s: got.append(json.loads(s.payload.to_bytes()))
    )
    sink = ZenohSink(ZenohConfig(enabled=True, mode="client", connect=ep, listen=[]))
    try:
        sink.open(ctx())
        assert sink.active
        assert sink._session.info.routers_zid() == [router.zid()]
        seq = 0
        deadline = time.monotonic() + 5
        while len(got) < 3 and time.monotonic() < deadline:
            sink.write(synthetic_result(seq, 2))
            seq += 1
            time.sleep(0.03)
        assert len(got) >= 3 and all(validation_errors("tracks", d) == [] for d in got)
        # the router answers liveliness for the vehicle it serves
        replies = list(ground.liveliness().get("eyeinsky/*/alive", timeout=2))
        assert [str(r.ok.key_expr) for r in replies] == ["eyeinsky/uav1/alive"]
    finally:
        sink.close()
        sub.undeclare()
        ground.close()
        router.close()


def test_publishers_use_plain_json_and_drop_congestion_control(vehicle_port):
    sink = ZenohSink(ZenohConfig(enabled=True, listen=[f"tcp/127.0.0.1:{vehicle_port}"], video=True))
    sink.open(ctx())
    try:
        assert set(sink._pubs) == {"tracks", "detections", "status", "video"}
        for kind, pub in sink._pubs.items():
            assert pub.congestion_control == zenoh.CongestionControl.DROP
            expected = zenoh.Encoding.IMAGE_JPEG if kind == "video" else zenoh.Encoding.APPLICATION_JSON
            assert pub.encoding == expected
    finally:
        sink.close()
