"""Latency an output adds to a frame: ``write()`` of each sink on synthetic results."""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

from app.sinks.async_sink import AsyncSink
from app.sinks.files_sink import FilesSink
from app.sinks.video_sink import VideoSink
from bench.common import md_table


def _factories(tmp: Path) -> dict[str, Any]:
    from app.sinks.zenoh_config import ZenohConfig
    from app.sinks.zenoh_sink import ZenohSink

    zcfg = ZenohConfig(enabled=True, listen=["tcp/127.0.0.1:0"])
    return {
        "files (inline)": lambda: FilesSink(),
        "files (async)": lambda: AsyncSink(FilesSink(), policy="drop_oldest"),
        "video (inline)": lambda: VideoSink(),
        "video (async)": lambda: AsyncSink(VideoSink(), policy="drop_oldest"),
        "zenoh": lambda: ZenohSink(zcfg),
    }


def run(frames: int = 300, tracks: int = 20) -> tuple[dict[str, Any], str]:
    """Every sink's ``write()`` latency at ``tracks`` tracks per frame, 640x480."""
    from bench.sink_latency import default_context, measure_sink_latency

    results: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="eyeinsky-sinks-") as tmp:
        ctx = default_context()
        ctx.out_dir = Path(tmp)
        for name, factory in _factories(Path(tmp)).items():
            results[name] = measure_sink_latency(factory, n_tracks=tracks, frames=frames, ctx=ctx)
    results.update(_mavlink(frames, tracks))
    rows = [[k, r["mean_ms"], r["p50_ms"], r["p99_ms"], r["max_ms"]] for k, r in results.items()]
    md = f"## Sink write() latency ({tracks} tracks per frame, {frames} frames, 640x480)\n\n" + md_table(
        ["sink", "mean ms", "p50 ms", "p99 ms", "max ms"], rows
    )
    return {"tracks": tracks, "frames": frames, "results": results}, md


def _mavlink(frames: int, tracks: int) -> dict[str, Any]:
    """The MAVLink sink to a local UDP peer (paced at 30 fps, all outputs on)."""
    from bench.mavlink_latency import measure_mavlink_latency

    r = measure_mavlink_latency(n_tracks=tracks, frames=frames, width=640, height=480)
    keep = ("mean_ms", "p50_ms", "p99_ms", "max_ms", "write_to_sent_ms_p99", "frames_sent", "frames_dropped")
    return {"mavlink": {k: r[k] for k in keep}}
