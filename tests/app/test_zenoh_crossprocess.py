"""The Zenoh sink seen from another process, as a ground station sees it (127.0.0.1 only, no multicast)."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import jsonschema
import numpy as np
import zenoh

from app.sinks.base import RunContext
from app.sinks.schemas import SCHEMA_DIR
from app.sinks.zenoh_config import ZenohConfig, session_config
from app.sinks.zenoh_sink import ZenohSink
from bench.sink_latency import synthetic_result

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def open_sink(port: int, **kw) -> ZenohSink:
    sink = ZenohSink(ZenohConfig(enabled=True, listen=[f"tcp/127.0.0.1:{port}"], **kw))
    sink.open(RunContext(out_dir=None, modality="rgb", intrinsics=None, fps=30.0, config={"zenoh": {"x": 1}}))
    assert sink.active
    return sink


def listen_cmd(port: int, *args: str, full_cli: bool = False) -> list[str]:
    # ``python -m app.commands.listen`` is the same command without importing every other subcommand
    entry = ["app.cli", "listen"] if full_cli else ["app.commands.listen"]
    return [sys.executable, "-m", *entry, "--connect", f"tcp/127.0.0.1:{port}", *args]


def test_listen_process_receives_tracks_that_validate(tmp_path):
    port = free_port()
    sink = open_sink(port)
    rec = tmp_path / "rec.jsonl"
    args = ["--key", "eyeinsky/uav1/tracks", "--count", "5", "--validate", "--record", str(rec)]
    proc = subprocess.Popen(
        listen_cmd(port, *args, "--timeout", "12", "-q", "--no-liveliness", full_cli=True),
        cwd=ROOT,
        env=ENV,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        seq, t0 = 0, time.monotonic()
        while proc.poll() is None and time.monotonic() - t0 < 14:  # publish until the listener has enough
            sink.write(synthetic_result(seq, 20))
            seq += 1
            time.sleep(0.03)
        _, err = proc.communicate(timeout=5)
    finally:
        if proc.poll() is None:
            proc.kill()
        sink.close()
    assert proc.returncode == 0, err
    lines = [json.loads(x) for x in rec.read_text().splitlines()]
    assert len(lines) == 5
    schema = json.loads((SCHEMA_DIR / "tracks.v1.json").read_text())
    frames = []
    for line in lines:
        assert line["key"] == "eyeinsky/uav1/tracks" and line["encoding"] == "application/json"
        assert line["valid"] is True
        jsonschema.validate(line["payload"], schema)  # independently of the listener's own check
        assert len(line["payload"]["tracks"]) == 20
        frames.append(line["payload"]["frame"])
    assert frames == sorted(frames) and len(set(frames)) == 5 and max(frames) < seq


def test_listen_process_queries_latest_tracks_and_config():
    port = free_port()
    sink = open_sink(port)
    try:
        for i in range(4):
            sink.write(synthetic_result(i, 6))
        deadline = time.monotonic() + 3
        while sink._latest_tracks is None and time.monotonic() < deadline:
            time.sleep(0.02)
        q = subprocess.run(
            listen_cmd(
                port,
                "--query",
                "eyeinsky/uav1/tracks/latest",
                "--query",
                "eyeinsky/uav1/config",
                "--validate",
            ),
            cwd=ROOT,
            env=ENV,
            capture_output=True,
            text=True,
            timeout=15,
        )
    finally:
        sink.close()
    assert q.returncode == 0, q.stderr
    latest, config = [json.loads(x) for x in q.stdout.splitlines()]
    assert latest["key"] == "eyeinsky/uav1/tracks/latest" and latest["kind"] == "reply"
    assert latest["valid"] is True
    assert latest["payload"]["frame"] == 3 and len(latest["payload"]["tracks"]) == 6
    assert config["key"] == "eyeinsky/uav1/config" and config["kind"] == "reply"
    assert config["payload"] == {"zenoh": {"x": 1}}


def _read_until(proc: subprocess.Popen, pred, timeout: float) -> list[dict]:
    """Lines of the listener's stdout until one satisfies ``pred`` (fails after ``timeout``)."""
    import selectors

    seen = []
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if not sel.select(timeout=max(0.0, deadline - time.monotonic())):
            continue
        line = proc.stdout.readline()
        if not line:
            break
        seen.append(json.loads(line))
        if pred(seen[-1]):
            return seen
    raise AssertionError(f"condition not met within {timeout} s; saw {seen}")


def test_liveliness_token_disappears_when_the_sink_closes():
    port = free_port()
    sink = open_sink(port)
    proc = subprocess.Popen(
        listen_cmd(port, "--key", "eyeinsky/*/alive", "--timeout", "14"),
        cwd=ROOT,
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        _read_until(proc, lambda r: r["kind"] == "alive" and r["key"] == "eyeinsky/uav1/alive", 10)
        sink.close()
        _read_until(proc, lambda r: r["kind"] == "gone" and r["key"] == "eyeinsky/uav1/alive", 5)
    finally:
        proc.kill()
        proc.communicate()
        sink.close()


VEHICLE = textwrap.dedent(
    """
    import sys, time
    from app.sinks.base import RunContext
    from app.sinks.zenoh_config import ZenohConfig
    from app.sinks.zenoh_sink import ZenohSink
    from bench.sink_latency import synthetic_result
    sink = ZenohSink(ZenohConfig(enabled=True, listen=["tcp/127.0.0.1:" + sys.argv[1]]))
    sink.open(RunContext(out_dir=None, modality="rgb", intrinsics=None, fps=30.0))
    print("up", flush=True)
    i = 0
    while True:
        sink.write(synthetic_result(i, 2)); i += 1; time.sleep(0.05)
    """
)


def test_liveliness_token_disappears_when_the_process_dies():
    port = free_port()
    vehicle = subprocess.Popen(
        [sys.executable, "-c", VEHICLE, str(port)], cwd=ROOT, env=ENV, stdout=subprocess.PIPE, text=True
    )
    ground = zenoh.open(session_config("peer", [f"tcp/127.0.0.1:{port}"], [], False))
    events = []
    sub = ground.liveliness().declare_subscriber(
        "eyeinsky/**", lambda s: events.append(str(s.kind)), history=True
    )
    try:
        assert vehicle.stdout.readline().strip() == "up"
        deadline = time.monotonic() + 10
        while "SampleKind.PUT" not in events and time.monotonic() < deadline:
            time.sleep(0.05)
        assert "SampleKind.PUT" in events
        assert [str(r.ok.key_expr) for r in ground.liveliness().get("eyeinsky/**", timeout=2)] == [
            "eyeinsky/uav1/alive"
        ]
        vehicle.kill()  # no clean close: the token must still go when the link drops
        vehicle.wait(5)
        deadline = time.monotonic() + 8
        while "SampleKind.DELETE" not in events and time.monotonic() < deadline:
            time.sleep(0.05)
        assert events[-1] == "SampleKind.DELETE"
        assert list(ground.liveliness().get("eyeinsky/**", timeout=1)) == []
    finally:
        if vehicle.poll() is None:
            vehicle.kill()
        sub.undeclare()
        ground.close()


STUCK_SUBSCRIBER = textwrap.dedent(
    """
    import sys, time, zenoh, json
    c = zenoh.Config()
    c.insert_json5("mode", '"peer"')
    c.insert_json5("connect/endpoints", json.dumps(["tcp/127.0.0.1:" + sys.argv[1]]))
    c.insert_json5("listen/endpoints", "[]")
    c.insert_json5("scouting/multicast/enabled", "false")
    s = zenoh.open(c)
    # a bounded channel nobody reads: once full, zenoh's network thread blocks and the link stalls
    sub = s.declare_subscriber("eyeinsky/**", zenoh.handlers.FifoChannel(4))
    while not (s.info.peers_zid() or s.info.routers_zid()):
        time.sleep(0.01)
    print("ready", flush=True)
    time.sleep(60)
    """
)


def test_subscriber_that_never_reads_does_not_slow_write():
    port = free_port()
    sink = open_sink(port, video=True, video_max_fps=20.0)
    stuck = subprocess.Popen(
        [sys.executable, "-c", STUCK_SUBSCRIBER, str(port)],
        cwd=ROOT,
        env=ENV,
        stdout=subprocess.PIPE,
        text=True,
    )
    results = [synthetic_result(i, 20) for i in range(300)]
    try:
        assert stuck.stdout.readline().strip() == "ready"
        time.sleep(0.3)  # its subscription reaches the sink
        # Fill the link to the stuck subscriber first (cheap big payloads on the same session, at the
        # tracks' priority), so the sink's own publications meet a full link from the first frame on.
        filler = sink._session.declare_publisher(
            "eyeinsky/uav1/fill",
            congestion_control=zenoh.CongestionControl.DROP,
            priority=zenoh.Priority.DATA_HIGH,
        )
        for _ in range(16):
            filler.put(bytes(1 << 20))
        filler.undeclare()
        times = []
        for r in results:
            t = time.perf_counter()
            sink.write(r)
            times.append((time.perf_counter() - t) * 1e3)
            time.sleep(0.005)  # the pipeline's own work between frames
        published_before_close = sink.published
        t0 = time.monotonic()
        sink.close()
        close_s = time.monotonic() - t0
    finally:
        stuck.kill()
        stuck.communicate()
    p99 = float(np.percentile(times, 99))
    print(
        f"write() with a stuck subscriber: p50 {np.median(times):.3f} p99 {p99:.3f} max {max(times):.3f} ms"
    )
    # A blocked put stalls for seconds; the margin only absorbs scheduling noise on a loaded 2-core box.
    assert p99 < 30.0, f"write() p99 {p99:.2f} ms with a stuck subscriber"
    # The publisher thread was not blocked by the stuck subscriber either (congestion control DROP):
    # it kept up with tracks + detections of every frame. With BLOCK it stalls at the first put.
    assert published_before_close > 500, published_before_close
    assert close_s < 3.5 and not sink._thread.is_alive()
