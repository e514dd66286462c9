"""LiveSource: latest-frame-wins with counted drops, and a camera that disappears ends the stream."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from app.errors import InputError
from app.sources.live_source import LiveSource


class FakeCapture:
    """Produces numbered frames every ``period`` s; after ``fail_after`` frames it returns nothing."""

    def __init__(self, period=0.002, fail_after=None, opened=True):
        self.period, self.fail_after, self.opened = period, fail_after, opened
        self.n = 0
        self.released = threading.Event()

    def isOpened(self):  # noqa: N802 - OpenCV's name
        return self.opened

    def read(self):
        time.sleep(self.period)
        if self.fail_after is not None and self.n >= self.fail_after:
            return False, None
        img = np.full((24, 32, 3), self.n % 256, np.uint8)
        self.n += 1
        return True, img

    def get(self, prop):
        return 0.0

    def release(self):
        self.released.set()


def test_slow_consumer_gets_latest_frames_and_drops_are_counted():
    cap = FakeCapture(period=0.002, fail_after=300)
    src = LiveSource("fake", capture_factory=lambda s: cap, queue_size=1, read_timeout_s=0.2)
    got, dropped = [], 0
    for item in src:
        got.append(item.frame.seq)
        dropped += item.dropped_before
        time.sleep(0.02)  # a pipeline 10x slower than the camera
    src.close()
    assert cap.released.is_set()
    assert got == sorted(got) and got[-1] == 299  # the newest frame is never the one dropped
    assert src.dropped > 0  # (how many depends on how the shared CPU schedules the two threads)
    # every captured frame was either delivered or counted as dropped
    assert len(got) + src.dropped == 300
    assert dropped == src.dropped  # each drop rides on the next delivered item
    assert any("lost" in w for w in src.warnings)


def test_timestamps_are_monotonic_host_time():
    cap = FakeCapture(period=0.001, fail_after=50)
    t0 = time.monotonic()
    src = LiveSource("fake", capture_factory=lambda s: cap, queue_size=8, read_timeout_s=0.1)
    ts = [item.frame.timestamp for item in src]
    src.close()
    assert all(b > a for a, b in zip(ts, ts[1:], strict=False))
    assert t0 <= ts[0] <= time.monotonic()


def test_camera_that_disappears_ends_the_stream_with_a_message():
    cap = FakeCapture(period=0.001, fail_after=10)
    src = LiveSource("cam7", capture_factory=lambda s: cap, queue_size=16, read_timeout_s=0.1)
    t0 = time.perf_counter()
    items = list(src)
    src.close()
    assert len(items) == 10
    assert time.perf_counter() - t0 < 2.0
    assert src.warnings and "cam7" in src.warnings[0] and "lost" in src.warnings[0]


def test_unopenable_camera_is_an_input_error():
    with pytest.raises(InputError, match="cam9: cannot open"):
        LiveSource("cam9", capture_factory=lambda s: FakeCapture(opened=False))
    with pytest.raises(InputError, match="delivers no frames"):
        LiveSource("cam9", capture_factory=lambda s: FakeCapture(fail_after=0))


def test_stream_that_drops_is_reopened_and_frames_keep_coming():
    caps = [
        FakeCapture(period=0.001, fail_after=5),
        FakeCapture(opened=False),
        FakeCapture(period=0.001, fail_after=7),
    ]
    calls = []

    def factory(spec):
        calls.append(spec)
        return caps[min(len(calls) - 1, len(caps) - 1)]

    src = LiveSource(
        "rtsp://127.0.0.1/x", capture_factory=factory, queue_size=64, read_timeout_s=0.05, reconnect_s=1.0
    )
    items = list(src)
    src.close()
    assert len(items) == 12  # 5 before the drop, 7 after the second reopen (the first one failed)
    assert [i.frame.seq for i in items] == list(range(12))
    assert src.reconnects == 1 and len(calls) >= 3  # it keeps trying the dead third capture until 1 s
    assert caps[0].released.is_set()
    assert any("reconnected" in w for w in src.warnings)
    assert "lost" in src.warnings[-1]  # the second capture ends too and no third one opens


def test_reconnect_gives_up_after_its_budget():
    first = FakeCapture(period=0.001, fail_after=3)
    n = {"calls": 0}

    def factory(spec):
        n["calls"] += 1
        return first if n["calls"] == 1 else FakeCapture(opened=False)

    src = LiveSource("cam3", capture_factory=factory, queue_size=8, read_timeout_s=0.05, reconnect_s=0.6)
    t0 = time.perf_counter()
    items = list(src)
    src.close()
    assert len(items) == 3
    assert 0.5 < time.perf_counter() - t0 < 3.0
    assert n["calls"] >= 3  # several attempts with growing pauses, not a busy loop
    assert src.reconnects == 0 and "lost" in src.warnings[-1]
