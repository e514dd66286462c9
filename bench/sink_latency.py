"""Time added per frame by an output sink: ``sink.write(result)`` on synthetic results.

Generic over sinks (Zenoh, MAVLink, files): give a factory that builds an unopened sink.

    python -m bench.sink_latency --sink zenoh --tracks 20 --frames 300
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from app.sinks.base import RunContext, Sink
from perception.types import (
    CLASS_NAMES,
    Attitude,
    Bearing,
    CameraIntrinsics,
    Detection,
    Frame,
    FrameResult,
    GeoPoint,
    Homography,
    RangeEstimate,
    Track,
    TrackState,
    VehiclePosition,
)


def synthetic_result(
    seq: int,
    n_tracks: int,
    width: int = 640,
    height: int = 480,
    image: np.ndarray | None = None,
    fps: float = 30.0,
) -> FrameResult:
    """A fully populated FrameResult: ``n_tracks`` confirmed tracks (bearing, range, geo) and detections.

    Boxes move deterministically with ``seq`` so consecutive frames differ like real output.
    """
    if image is None:
        image = np.zeros((height, width, 3), np.uint8)
    intr = CameraIntrinsics.from_hfov(width, height, 0.6)
    t = seq / fps
    tracks, dets = [], []
    for k in range(n_tracks):
        cx = (40 + 37 * k + 3 * seq) % (width - 40) + 20
        cy = (30 + 23 * k + seq) % (height - 40) + 20
        box = np.array([cx - 12.0, cy - 8.0, cx + 12.0, cy + 8.0])
        scores = {c: 1.0 / len(CLASS_NAMES) for c in CLASS_NAMES}
        az, el = (cx - width / 2) / intr.fx, -(cy - height / 2) / intr.fy
        tracks.append(
            Track(
                track_id=k + 1,
                box=box,
                score=0.8,
                state=TrackState.CONFIRMED if k % 4 else TrackState.TENTATIVE,
                label=CLASS_NAMES[k % len(CLASS_NAMES)],
                label_confidence=0.7,
                class_scores=scores,
                class_locked=k % 2 == 0,
                age=seq + 1,
                hits=seq + 1,
                time_since_update=0,
                velocity=(3.0 * fps, 1.0 * fps),
                bearing=Bearing(az, el, az, el + 0.1, az + 1.0, el + 0.1, 24 / intr.fx, 16 / intr.fy),
                range=RangeEstimate(150.0 + k, 40.0, CLASS_NAMES[k % len(CLASS_NAMES)]),
                geo=GeoPoint(47.39 + 1e-5 * k, 8.54 + 1e-5 * k, 520.0, 35.0),
            )
        )
        dets.append(Detection(box=box + 0.5, score=0.75, class_id=k % len(CLASS_NAMES)))
    return FrameResult(
        frame=Frame(image=image, timestamp=t, seq=seq, modality="rgb", intrinsics=intr),
        tracks=tracks,
        detections=dets,
        homography=Homography(np.eye(3), "imu+flow", 0.8),
        attitude=Attitude(t, 0.01, 0.02, 1.0),
        position=VehiclePosition(t, 47.39, 8.54, 500.0, 100.0),
        timings_ms={"egomotion": 4.0, "detect": 20.0, "track": 1.0, "total": 27.0},
    )


def default_context(width: int = 640, height: int = 480) -> RunContext:
    """A RunContext like a simulated RGB run's."""
    return RunContext(
        out_dir=None,
        modality="rgb",
        intrinsics=CameraIntrinsics.from_hfov(width, height, 0.6),
        fps=30.0,
        simulated=True,
        source="bench:synthetic",
        config={"bench": True},
    )


def _percentile(sorted_ms: list[float], q: float) -> float:
    # nearest-rank percentile: p99 of 300 samples is the 297th smallest, a real observed value
    rank = max(1, math.ceil(q / 100.0 * len(sorted_ms)))
    return sorted_ms[rank - 1]


def measure_sink_latency(
    sink_factory: Callable[[], Sink],
    n_tracks: int = 20,
    frames: int = 300,
    ctx: RunContext | None = None,
    width: int = 640,
    height: int = 480,
    warmup: int = 5,
    interval_s: float = 0.0,
    before_close: Callable[[Sink], None] | None = None,
) -> dict[str, Any]:
    """Open a sink, time ``write()`` on ``frames`` synthetic results, close it.

    Args:
        sink_factory: builds an unopened sink; it is opened with ``ctx`` and closed afterwards.
        n_tracks: tracks (and detections) per frame.
        frames: timed frames (after ``warmup`` untimed ones).
        ctx: run context; a simulated 640x480 RGB run by default.
        width, height: synthetic image size.
        warmup: untimed frames first (first-call costs such as lazy imports).
        interval_s: sleep between frames, standing in for the pipeline's own work.
        before_close: called with the sink after the last write (e.g. to wait until it has flushed).

    Returns:
        ``mean_ms``, ``p50_ms``, ``p99_ms``, ``max_ms`` of ``write()`` plus ``frames``, ``n_tracks``,
        ``open_ms``, ``close_ms`` and, for sinks exposing ``background_cpu_s``,
        ``background_cpu_ms_per_frame``; ``dropped`` for sinks counting discarded results.
    """
    ctx = ctx or default_context(width, height)
    image = np.zeros((height, width, 3), np.uint8)
    results = [synthetic_result(i, n_tracks, width, height, image) for i in range(warmup + frames)]
    sink = sink_factory()
    t0 = time.perf_counter()
    sink.open(ctx)
    open_ms = (time.perf_counter() - t0) * 1e3
    times: list[float] = []
    try:
        for i, r in enumerate(results):
            t = time.perf_counter()
            sink.write(r)
            dt = (time.perf_counter() - t) * 1e3
            if i >= warmup:
                times.append(dt)
            if interval_s > 0:
                time.sleep(interval_s)
        if before_close is not None:
            before_close(sink)
    finally:
        t0 = time.perf_counter()
        sink.close()
        close_ms = (time.perf_counter() - t0) * 1e3
    s = sorted(times)
    extra = {}
    if hasattr(sink, "background_cpu_s"):  # sinks that serialise/publish on their own thread
        extra["background_cpu_ms_per_frame"] = float(sink.background_cpu_s) * 1e3 / len(results)
    for attr in ("queue_dropped", "dropped"):  # results a queueing sink discarded (it fell behind)
        if isinstance(getattr(sink, attr, None), int):
            extra["dropped"] = int(getattr(sink, attr))
            break
    return {
        **extra,
        "mean_ms": sum(s) / len(s),
        "p50_ms": _percentile(s, 50),
        "p99_ms": _percentile(s, 99),
        "max_ms": s[-1],
        "frames": len(s),
        "n_tracks": n_tracks,
        "open_ms": open_ms,
        "close_ms": close_ms,
    }


def _zenoh_factory(args: argparse.Namespace) -> Callable[[], Sink]:
    from app.sinks.zenoh_config import ZenohConfig
    from app.sinks.zenoh_sink import ZenohSink

    cfg = ZenohConfig(enabled=True, listen=[f"tcp/127.0.0.1:{args.port}"], video=args.video)
    return lambda: ZenohSink(cfg)


def main(argv: list[str] | None = None) -> int:
    """Print one benchmark line for the chosen sink."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sink", choices=("zenoh",), default="zenoh")
    p.add_argument("--tracks", type=int, default=20)
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--interval-ms", type=float, default=0.0, help="sleep between frames")
    p.add_argument("--port", type=int, default=0, help="zenoh listen port on 127.0.0.1 (0: any free port)")
    p.add_argument("--video", action="store_true", help="also publish annotated JPEG (zenoh)")
    args = p.parse_args(argv)
    res = measure_sink_latency(
        _zenoh_factory(args), n_tracks=args.tracks, frames=args.frames, interval_s=args.interval_ms / 1e3
    )
    print(
        f"{args.sink} sink write() at {res['n_tracks']} tracks over {res['frames']} frames: "
        f"mean {res['mean_ms']:.3f} ms, p50 {res['p50_ms']:.3f} ms, p99 {res['p99_ms']:.3f} ms, "
        f"max {res['max_ms']:.3f} ms (open {res['open_ms']:.1f} ms, close {res['close_ms']:.1f} ms)"
    )
    if "background_cpu_ms_per_frame" in res:
        print(
            f"  + publisher thread CPU {res['background_cpu_ms_per_frame']:.3f} ms/frame (not in write()), "
            f"{res.get('dropped', 0)} results dropped"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
