"""The sink benchmark measures every sink, and shows the async wrapper taking the cost off the loop."""

from __future__ import annotations

from bench import sinks


def test_sink_benchmark_covers_every_sink():
    data, md = sinks.run(frames=20, tracks=5)
    res = data["results"]
    assert {"files (inline)", "files (async)", "video (inline)", "video (async)", "zenoh", "mavlink"} <= set(
        res
    )
    for r in res.values():
        assert 0 <= r["p50_ms"] <= r["p99_ms"] <= r["max_ms"]
    # encoding a frame costs milliseconds; handing it to the async wrapper costs far less
    assert res["video (async)"]["p50_ms"] * 10 < res["video (inline)"]["p50_ms"]
    assert "| mavlink |" in md
