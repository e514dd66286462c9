"""The run loop: source -> pipeline -> sinks, with timing, drop counting and a clean stop."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence

from app.runtime.attitude import AttitudeGate
from app.runtime.load_shedding import LoadShedder
from app.runtime.pipeline import Pipeline
from app.runtime.signals import StopFlag
from app.runtime.stats import RunStats
from app.sinks.base import Sink
from app.sources.base import FrameSource, SourceItem, StreamGuard
from perception.types import Attitude, VehiclePosition

log = logging.getLogger(__name__)

MAX_FAILURES_IN_ROW = 10
PIPELINE_FAILED = "pipeline_failed"  # stop reason when a stage keeps failing
TelemetryFn = Callable[[float], tuple[Attitude | None, VehiclePosition | None]]


def run_loop(
    source: FrameSource,
    pipeline: Pipeline,
    sinks: Sequence[Sink],
    *,
    stop: StopFlag | None = None,
    telemetry: TelemetryFn | None = None,
    max_frames: int | None = None,
    progress: bool = False,
    on_item: Callable[[SourceItem], None] | None = None,
    shedder: LoadShedder | None = None,
) -> RunStats:
    """Process ``source`` until it ends, ``stop`` is set or ``max_frames`` frames are done.

    Source and sinks must already be open; the caller closes them (also after an exception). Telemetry that
    rides on an item (the simulator) wins over ``telemetry`` (a buffer read at the frame time).
    ``on_item`` sees every item before processing (the run uses it to collect simulator GT).
    ``shedder`` sees every processed frame's timings (a live source's load shedding).
    """
    stop = stop or StopFlag()
    stop_on = getattr(source, "stop_on", None)
    if stop_on is not None:  # a live source waiting for a frame that never comes must still see a stop
        stop_on(stop)
    stats = RunStats(warnings=source.warnings)
    guard = StreamGuard(source.info.fps, stats.warnings)
    gate = AttitudeGate(stats.warnings)
    live = source.info.live
    bar = None
    if progress and not live:
        from tqdm import tqdm

        total = source.info.num_frames
        if max_frames is not None:
            total = min(total, max_frames) if total else max_frames
        bar = tqdm(total=total, unit="frame", dynamic_ncols=True, leave=False)
    t_start = time.perf_counter()
    failed_in_row = 0
    try:
        for item in source:
            if stop.is_set():
                break
            frame = guard.apply(item.frame)
            att, pos = item.attitude, item.position
            if att is None and telemetry is not None:
                att, pos = telemetry(frame.timestamp)
            att = gate(att, frame.seq)
            stats.attitude_rejected = gate.rejected
            if att is None:
                stats.frames_without_attitude += 1
            if on_item is not None:
                on_item(item)
            try:
                result = pipeline.process(frame, att, pos)
            except Exception as exc:
                # One bad frame must not end a flight's worth of tracking; a stage that keeps
                # failing is a bug and ends the run (outputs are still finalised by the caller).
                failed_in_row += 1
                stats.frames_failed += 1
                if stats.frames_failed == 1:
                    log.exception("frame %d: pipeline failed", frame.seq)
                    stats.warnings.append(
                        f"frame {frame.seq}: pipeline failed ({type(exc).__name__}: {exc}); frame skipped"
                    )
                if failed_in_row >= MAX_FAILURES_IN_ROW:
                    # Stop, not raise: the caller still closes the sinks and writes the summary,
                    # which says why the run ended.
                    stats.error = (
                        f"stopped after {MAX_FAILURES_IN_ROW} failed frames in a row, last at frame "
                        f"{frame.seq} ({type(exc).__name__}: {exc})"
                    )
                    stats.warnings.append(stats.error)
                    stop.set(PIPELINE_FAILED)
                    break
                continue
            failed_in_row = 0
            stats.source_dropped += item.dropped_before
            result.dropped_frames = item.dropped_before
            t_sinks = time.perf_counter()
            for s in sinks:
                s.write(result)
            sinks_ms = (time.perf_counter() - t_sinks) * 1e3
            # per-frame latency the run sees: the stages plus handing the result to every sink
            timings = {
                **result.timings_ms,
                "sinks": sinks_ms,
                "frame": result.timings_ms.get("total", 0.0) + sinks_ms,
            }
            if live:  # capture to output, queueing included (live timestamps are host monotonic)
                timings["capture_to_output"] = (time.monotonic() - frame.timestamp) * 1e3
            stats.add(timings, result.homography.source)
            if shedder is not None:
                shedder.observe(timings, frame.timestamp, item.dropped_before)
            if bar is not None:
                bar.update(1)
            if max_frames is not None and stats.frames >= max_frames:
                stop.set("max_frames")
                break
    finally:
        stats.wall_s = time.perf_counter() - t_start
        stats.stopped_by = stop.reason
        # a live source also counts frames it dropped after the last one it delivered
        stats.source_dropped = max(stats.source_dropped, int(getattr(source, "dropped", 0)))
        if bar is not None:
            bar.close()
    if stats.frames == 0 and stop.reason is None:
        stats.warnings.append("the source delivered no frame")
    return stats
