"""bench/sink_latency: generic timing of sink.write on synthetic results."""

from __future__ import annotations

import socket
import time

from app.sinks.base import RunContext
from app.sinks.zenoh_config import ZenohConfig
from app.sinks.zenoh_sink import ZenohSink
from bench.sink_latency import measure_sink_latency


class SleepySink:
    """A sink whose write takes a known time and that records what it saw."""

    name = "sleepy"

    def __init__(self, delay_s: float) -> None:
        self.delay_s = delay_s
        self.opened: RunContext | None = None
        self.seqs: list[int] = []
        self.tracks: list[int] = []
        self.closed = False

    def open(self, ctx: RunContext) -> None:
        self.opened = ctx

    def write(self, result) -> None:
        self.seqs.append(result.frame.seq)
        self.tracks.append(len(result.tracks))
        time.sleep(self.delay_s)

    def close(self) -> None:
        self.closed = True


def test_measures_write_time_of_any_sink():
    sinks: list[SleepySink] = []

    def factory():
        sinks.append(SleepySink(0.002))
        return sinks[-1]

    r = measure_sink_latency(factory, n_tracks=7, frames=30, warmup=3)
    [s] = sinks
    assert s.opened is not None and s.closed
    assert s.seqs == list(range(33)) and set(s.tracks) == {7}
    assert r["frames"] == 30 and r["n_tracks"] == 7
    assert 2.0 <= r["p50_ms"] <= r["p99_ms"] <= r["max_ms"]
    assert 2.0 <= r["mean_ms"] < 20.0


def test_zenoh_sink_write_is_cheap_at_20_tracks():
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    cfg = ZenohConfig(enabled=True, listen=[f"tcp/127.0.0.1:{port}"])
    r = measure_sink_latency(lambda: ZenohSink(cfg), n_tracks=20, frames=100, interval_s=0.005)
    # write() only snapshots and enqueues; serialisation runs on the publisher thread
    assert r["p50_ms"] < 2.0, r
    assert r["background_cpu_ms_per_frame"] > 0.0
