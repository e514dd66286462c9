"""A live stream that goes quiet: FFmpeg's 30 s waits must not override the source's own timeouts."""

from __future__ import annotations

import os
import signal
import socket
import threading
import time
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import cv2
import numpy as np
import pytest

from app.config import SourceConfig
from app.errors import InputError
from app.runtime.signals import StopFlag
from app.sources.factory import open_source
from app.sources.live_source import LiveSource

FRAMES_PER_CONNECTION = 5


class StallingMjpegHandler(BaseHTTPRequestHandler):
    """Sends a few JPEG frames as multipart/x-mixed-replace, then keeps the connection open, silent."""

    release: threading.Event  # set by the fixture at teardown

    def log_message(self, *args) -> None:
        pass

    def do_GET(self) -> None:  # noqa: N802 - http.server's name
        ok, jpg = cv2.imencode(".jpg", np.full((48, 64, 3), 128, np.uint8))
        assert ok
        part = jpg.tobytes()
        self.send_response(200)
        self.send_header("Content-Type", "multipart/x-mixed-replace; boundary=frame")
        self.end_headers()
        try:
            for _ in range(FRAMES_PER_CONNECTION):
                head = b"--frame\r\nContent-Type: image/jpeg\r\nContent-Length: %d\r\n\r\n" % len(part)
                self.wfile.write(head + part + b"\r\n")
                self.wfile.flush()
                time.sleep(0.02)
            self.release.wait(30)
        except OSError:  # the client went away
            pass


@pytest.fixture
def stalling_url() -> Iterator[str]:
    release = threading.Event()
    handler = type("Handler", (StallingMjpegHandler,), {"release": release})
    server = ThreadingHTTPServer(("127.0.0.1", 0), handler)
    server.daemon_threads = True
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}/stream.mjpg"
    release.set()
    server.shutdown()
    server.server_close()


@pytest.fixture
def silent_url() -> Iterator[str]:
    """A port that completes the TCP handshake (the kernel's backlog) and then never answers."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.bind(("127.0.0.1", 0))
    sock.listen(4)
    yield f"http://127.0.0.1:{sock.getsockname()[1]}/stream.mjpg"
    sock.close()  # resets pending connections, so an abandoned open returns


def test_stall_uses_the_configured_read_timeout_and_ends_the_stream(stalling_url):
    cfg = SourceConfig(spec=stalling_url, live_queue_size=64, live_read_timeout_s=1.0, live_reconnect_s=0.0)
    src = open_source(cfg)
    try:
        items, last = 0, time.monotonic()
        for _ in src:
            items, last = items + 1, time.monotonic()
        quiet_for = time.monotonic() - last
    finally:
        src.close()
    assert items == FRAMES_PER_CONNECTION
    assert 0.9 < quiet_for < 3.0  # live_read_timeout_s, not FFmpeg's 30 s
    assert any("no frame for" in w and "lost" in w for w in src.warnings)


def test_stall_is_reported_and_the_stream_reopened(stalling_url):
    src = LiveSource(stalling_url, queue_size=64, read_timeout_s=1.0, reconnect_s=5.0)
    t0 = time.monotonic()
    try:
        items = 0
        for _ in src:
            items += 1
            if items == FRAMES_PER_CONNECTION + 1:  # the first frame of the reopened connection
                break
        took = time.monotonic() - t0
    finally:
        src.close()
    assert items == FRAMES_PER_CONNECTION + 1 and took < 4.0
    assert src.reconnects == 1
    assert any("no frame for" in w and "reconnecting" in w for w in src.warnings)
    assert any("reconnected" in w for w in src.warnings)


def test_stop_request_while_stalled_ends_iteration_at_once(stalling_url):
    src = LiveSource(stalling_url, queue_size=64, read_timeout_s=2.0, reconnect_s=10.0)
    flag = StopFlag()
    src.stop_on(flag)
    timer = threading.Timer(0.3, flag.set, ("SIGINT",))
    try:
        items = 0
        for _ in src:
            items += 1
            if items == FRAMES_PER_CONNECTION:
                t_stop = time.monotonic() + 0.3
                timer.start()
        ended = time.monotonic()
    finally:
        timer.cancel()
        src.close()
    closed = time.monotonic()
    assert items == FRAMES_PER_CONNECTION
    assert ended - t_stop < 0.5  # not after the 2 s read timeout and 10 s of reconnects
    assert closed - ended < 1.5  # close does not wait out the stalled read either
    assert not any("no frame for" in w for w in src.warnings)  # it ended by the request


def test_server_that_never_answers_fails_the_open_within_the_timeout(silent_url):
    t0 = time.monotonic()
    with pytest.raises(InputError, match="cannot open"):
        LiveSource(silent_url, read_timeout_s=0.5)
    assert time.monotonic() - t0 < 3.0  # 2 x read_timeout_s, not FFmpeg's 30 s


def test_sigint_during_a_hanging_open_is_handled_at_once(silent_url):
    # A background job of a non-interactive shell inherits SIGINT ignored; the CLI's is the default.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
    t0 = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            LiveSource(silent_url, read_timeout_s=5.0)  # FFmpeg would block for the 10 s open timeout
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert time.monotonic() - t0 < 1.5
