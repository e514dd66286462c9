"""bench/mavlink_latency: the MAVLink sink's cost on the pipeline thread and what a local peer receives."""

from __future__ import annotations

from bench.mavlink_latency import measure_mavlink_latency


def test_measure_mavlink_latency_at_20_tracks():
    r = measure_mavlink_latency(n_tracks=20, frames=40, fps=40.0)
    assert r["frames"] == 40
    assert r["frames_sent"] + r["frames_dropped"] == 40 and r["frames_dropped"] == 0
    assert 0 < r["p50_ms"] < 5.0  # the pipeline thread only copies and enqueues
    # per frame: tracking status + obstacles for the confirmed tracks (+ ADSB at 2 Hz per target)
    assert r["tx_messages"] >= 40 * 16 and r["datagrams_received"] >= 0.9 * r["tx_messages"]
