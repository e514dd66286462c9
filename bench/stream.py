"""``eyeinsky bench stream``: glass-to-glass latency of the live video on loopback.

Per frame: capture (the moment the frame is handed over) -> overlay -> H.264 encode -> RTP/UDP ->
PyAV receiver -> decoded picture. Frames are the simulator's, prerendered, sent at the source rate
(30 fps) with every ground-truth object drawn as a track, so the overlay costs what it costs in a
run. Encode ms is libx264's (one thread); "share of frame" is overlay + encode against the frame
period, the time the stream's worker takes from a core the pipeline would otherwise have.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from app.runtime.stats import latency_stats
from app.sinks.base import RunContext
from app.sinks.ground_config import StreamConfig
from app.sinks.h264 import CLOCK_HZ
from app.sinks.stream_sink import StreamSink
from app.sources.memory import prerender_sim
from bench.rtp_receiver import MarkerBitReceiver, RtpReceiver, free_rtp_port
from perception.types import FrameResult, Homography, Track, TrackState

SIZES = ((360, 360), (640, 512), (1280, 720))


def _result(item, seq: int) -> FrameResult:
    tracks = [
        Track(
            track_id=int(g.track_id),
            box=np.asarray(g.box, dtype=float),
            score=0.9,
            state=TrackState.CONFIRMED,
            label=g.class_name,
            label_confidence=0.9,
        )
        for g in (item.gt or [])
    ]
    return FrameResult(
        frame=item.frame,
        tracks=tracks,
        detections=[],
        homography=Homography.identity(),
        timings_ms={"total": 0.0},
    )


def bench_size(
    width: int, height: int, frames: int, fps: float = 30.0, scenario: str = "M2", receiver: str = "marker"
) -> dict[str, Any]:
    """Stream ``frames`` frames at ``width`` x ``height``; time each from capture to decoded picture."""
    src = prerender_sim(scenario, "rgb", width=width, height=height, frames=frames)
    items = list(src)
    port = free_rtp_port()
    if receiver == "marker":
        rx = MarkerBitReceiver(port, idle_timeout_s=1.5).start()
    else:
        rx = RtpReceiver(port, keep_images=False, idle_timeout_s=1.5).start()
    sink = StreamSink(StreamConfig(enabled=True, port=port, pace=False))
    sink.open(RunContext(None, "rgb", src.info.intrinsics, fps))
    t_cap: dict[int, float] = {}
    period = 1.0 / fps
    t0 = time.perf_counter()
    for k, item in enumerate(items):
        due = t0 + k * period
        now = time.perf_counter()
        if due > now:
            time.sleep(due - now)
        r = _result(item, k)
        r.frame.timestamp = k * period
        t_cap[round(k * period * CLOCK_HZ)] = time.perf_counter()
        sink.write(r)
    sink.close()
    decoded = rx.wait_idle(20)
    g2g = [(d.t_recv - t_cap[d.pts]) * 1000.0 for d in decoded if d.pts in t_cap]
    rep = sink.report()
    span = len(items) * period
    enc = latency_stats(sink.encode_ms)
    ann = latency_stats(sink.annotate_ms)
    return {
        "size": f"{width}x{height}",
        "frames_sent": rep["frames_sent"],
        "frames_decoded": len(decoded),
        "glass_to_glass_ms": latency_stats(g2g),
        "encode_ms": enc,
        "overlay_ms": ann,
        "kbps": round(8 * rep["bytes"] / span / 1000.0, 1),
        "share_of_frame": round((enc["mean"] + ann["mean"]) / (period * 1000.0), 4),
        "receiver_error": rx.error,
    }


def pipeline_overhead(cfg, width: int = 640, height: int = 512, frames: int = 60) -> dict[str, Any]:
    """What the stream adds to the whole pipeline: CPU time per frame (all threads) without and with it.

    CPU time rather than wall time: it is what the stream takes from the pipeline, and far less
    disturbed than latency by other work on the machine. Foxglove outputs off in both runs.
    """
    from bench.stages import bench_size as pipeline_bench

    fox = cfg.foxglove.model_copy(update={"mcap": False, "websocket": False})
    off = cfg.model_copy(update={"stream": cfg.stream.model_copy(update={"enabled": False}), "foxglove": fox})
    on_stream = cfg.stream.model_copy(update={"enabled": True, "port": free_rtp_port(), "pace": False})
    on = cfg.model_copy(update={"stream": on_stream, "foxglove": fox})
    both = cfg.model_copy(
        update={"stream": on_stream, "foxglove": cfg.foxglove.model_copy(update={"mcap": True})}
    )
    a = pipeline_bench(off, width, height, frames, "M2", "rgb")
    b = pipeline_bench(on, width, height, frames, "M2", "rgb")
    c = pipeline_bench(both, width, height, frames, "M2", "rgb")
    return {
        "cpu_ms_per_frame_with_mcap": round(c["cpu_ms_per_frame"], 2),
        "added_share_with_mcap": round(c["cpu_ms_per_frame"] / a["cpu_ms_per_frame"] - 1.0, 4),
        "size": f"{width}x{height}",
        "cpu_ms_per_frame_without": round(a["cpu_ms_per_frame"], 2),
        "cpu_ms_per_frame_with": round(b["cpu_ms_per_frame"], 2),
        "added_share": round(b["cpu_ms_per_frame"] / a["cpu_ms_per_frame"] - 1.0, 4),
        "frame_p50_ms_without": round(a["latency_p50_ms"], 2),
        "frame_p50_ms_with": round(b["latency_p50_ms"], 2),
    }


def run(frames: int = 150, sizes=SIZES, cfg=None) -> tuple[dict[str, Any], str]:
    """The table and its data for every size (and, given the app config, the pipeline overhead)."""
    rows = [bench_size(w, h, frames) for w, h in sizes]
    ffmpeg = [bench_size(w, h, frames, receiver="ffmpeg") for w, h in sizes]
    md = [
        "## Live stream, glass to glass (loopback, 30 fps, 2 Mbit/s, ultrafast/zerolatency, 1 thread)",
        "",
        "| size | p50 ms | p99 ms | encode mean ms | encode p99 ms | overlay mean ms | kbit/s | decoded "
        "| share of frame | p50 / p99 ms, FFmpeg receiver |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r, f in zip(rows, ffmpeg, strict=True):
        g, e, a, gf = r["glass_to_glass_ms"], r["encode_ms"], r["overlay_ms"], f["glass_to_glass_ms"]
        md.append(
            f"| {r['size']} | {g['p50']:.1f} | {g['p99']:.1f} | {e['mean']:.2f} | {e['p99']:.2f} "
            f"| {a['mean']:.2f} | {r['kbps']:.0f} | {r['frames_decoded']}/{r['frames_sent']} "
            f"| {100 * r['share_of_frame']:.1f} % | {gf['p50']:.1f} / {gf['p99']:.1f} |"
        )
    md += [
        "",
        "share of frame: overlay + encode mean over the 33.3 ms frame period (the stream's worker-thread "
        "time). Goal at 640x512: p99 <= 100 ms, encode <= 5 ms mean. The main columns complete each "
        "picture on the RTP marker bit, as QGC's GStreamer rtph264depay does; FFmpeg's demuxer (last "
        "column, PyAV with an SDP) closes an access unit only when the next one starts, a frame later.",
    ]
    data: dict[str, Any] = {"rows": rows, "ffmpeg_receiver": ffmpeg}
    if cfg is not None:
        o = pipeline_overhead(cfg, frames=min(frames, 60))
        data["pipeline_overhead"] = o
        md += [
            "",
            f"## What the stream adds to the pipeline ({o['size']}, sim:M2, CPU time of all threads "
            "per frame)",
            "",
            "| without ms | with stream ms | added | + run.mcap ms | added | frame p50 without / with ms |",
            "|---|---|---|---|---|---|",
            f"| {o['cpu_ms_per_frame_without']:.1f} | {o['cpu_ms_per_frame_with']:.1f} "
            f"| {100 * o['added_share']:.1f} % | {o['cpu_ms_per_frame_with_mcap']:.1f} "
            f"| {100 * o['added_share_with_mcap']:.1f} % "
            f"| {o['frame_p50_ms_without']:.1f} / {o['frame_p50_ms_with']:.1f} |",
            "",
            "Goal: the stream adds <= 10 %. run.mcap (on by default) encodes the raw picture once more.",
        ]
    return data, "\n".join(md)
