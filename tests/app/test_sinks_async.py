"""AsyncSink: a slow sink never blocks the caller (drop-oldest), or loses nothing (block policy)."""

from __future__ import annotations

import time

import numpy as np

from app.sinks.async_sink import AsyncSink
from perception.types import CameraIntrinsics, Frame, FrameResult, Homography


def result(i: int) -> FrameResult:
    K = CameraIntrinsics.from_hfov(8, 8, 0.6)  # noqa: N806
    return FrameResult(
        Frame(np.zeros((8, 8, 3), np.uint8), i / 30, i, "rgb", K), [], [], Homography.identity()
    )


class SlowSink:
    name = "slow"

    def __init__(self, delay: float):
        self.delay = delay
        self.seen: list[int] = []
        self.closed = False

    def open(self, ctx):
        pass

    def write(self, r):
        time.sleep(self.delay)
        self.seen.append(r.frame.seq)

    def close(self):
        self.closed = True


def test_slow_sink_drops_oldest_instead_of_blocking():
    inner = SlowSink(0.05)
    s = AsyncSink(inner, maxsize=4, policy="drop_oldest")
    s.open(None)
    t0 = time.perf_counter()
    for i in range(100):
        s.write(result(i))
    elapsed = time.perf_counter() - t0
    assert elapsed < 0.5  # 100 writes into a 50 ms/frame sink would take 5 s if they blocked
    s.close()
    assert inner.closed
    assert s.dropped > 80
    assert len(inner.seen) + s.dropped == 100
    assert inner.seen[-1] == 99  # the newest result is always delivered
    assert inner.seen == sorted(inner.seen)


def test_block_policy_delivers_everything_in_order():
    inner = SlowSink(0.001)
    s = AsyncSink(inner, maxsize=2, policy="block")
    s.open(None)
    for i in range(50):
        s.write(result(i))
    s.close()
    assert inner.seen == list(range(50)) and s.dropped == 0


def test_failing_sink_is_counted_not_raised():
    class Broken(SlowSink):
        def write(self, r):
            raise OSError("disk full")

    inner = Broken(0)
    s = AsyncSink(inner, maxsize=8)
    s.open(None)
    for i in range(5):
        s.write(result(i))
    s.close()
    assert s.errors == 5 and inner.closed
