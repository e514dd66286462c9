"""Construct the real stages and sinks from an :class:`AppConfig`."""

from __future__ import annotations

import logging
from pathlib import Path

from app.config import REPO_ROOT, AppConfig
from app.errors import InputError
from app.runtime.pipeline import Pipeline
from app.sinks.async_sink import AsyncSink
from app.sinks.base import Sink
from perception.detection.onnx_detector import capped_scale
from perception.types import Frame, Modality, Track

log = logging.getLogger(__name__)


class NoClassifier:
    """Stands in for the classifier when ``classifier.enabled`` is false: tracks stay ``unknown``."""

    def update(self, frame: Frame, tracks: list[Track]) -> list[Track]:
        return list(tracks)


def build_classifier(cfg: AppConfig, modality: Modality, warnings: list[str] | None = None):
    """The track classifier for ``modality``; without its model files, a warning and :class:`NoClassifier`."""
    from perception.classification.voting import build_track_classifier

    if not cfg.classifier.enabled:
        return NoClassifier()
    try:
        return build_track_classifier(cfg.classifier, modality, root=REPO_ROOT)
    except InputError as exc:
        msg = f"classifier unavailable ({exc}); tracks stay 'unknown'"
        log.warning(msg)
        if warnings is not None:
            warnings.append(msg)
        return NoClassifier()


def build_pipeline(cfg: AppConfig, modality: Modality, warnings: list[str] | None = None) -> Pipeline:
    """The five stages for one camera of ``modality``, configured from ``cfg``.

    Also applies ``runtime.opencv_threads``, which is process-wide: the stages' threading is fixed here.
    """
    import cv2

    from perception.detection import build_detector
    from perception.egomotion import EgoMotionEstimator
    from perception.geometry import TargetGeometry
    from perception.tracking import ByteTracker
    from perception.tracking.appearance import box_contrast

    if cfg.runtime.opencv_threads is not None:
        cv2.setNumThreads(cfg.runtime.opencv_threads)
    return Pipeline(
        egomotion=EgoMotionEstimator(cfg.egomotion),
        detector=build_detector(cfg.detector, modality, root=REPO_ROOT),
        tracker=ByteTracker(cfg.tracker),
        classifier=build_classifier(cfg, modality, warnings),
        geometry=TargetGeometry(cfg.geometry),
        appearance=box_contrast if cfg.tracker.reentry.appearance_weight > 0 else None,
        overlap_egomotion=cfg.runtime.overlap_egomotion,
    )


def detector_input_line(detector, width: int, height: int, cfg: AppConfig) -> str | None:
    """One start-up line: the detector's input size for this camera, and why when the pixel cap set it."""
    if not hasattr(detector, "input_size"):
        return None
    iw, ih = detector.input_size(width, height)
    line = f"detector input: {iw}x{ih} for {width}x{height} frames"
    cap = cfg.detector.max_input_pixels
    scale = getattr(detector, "scale", None)
    if scale is not None and capped_scale(width, height, scale, cap) < scale:
        line += (
            f" (scaled {iw / width:.2f}, not {scale:g}: detector.max_input_pixels {cap} keeps the frame "
            "rate; raise it for range on small targets)"
        )
    return line


def build_sinks(cfg: AppConfig, out_dir: Path | None, live: bool, simulated: bool = False) -> list[Sink]:
    """The enabled sinks, each able to keep up or wrapped so it cannot stall the loop.

    File outputs of an offline run must be complete, so their wrapper blocks when its queue is
    full; for live sources the wrapper drops the oldest result instead. Network sinks keep their
    own drop-oldest queues.
    """
    from app.sinks.files_sink import FilesSink
    from app.sinks.video_sink import VideoSink

    out = cfg.outputs
    policy = "drop_oldest" if live else "block"
    sinks: list[Sink] = []
    if out_dir is not None and out.video:
        sinks.append(
            AsyncSink(
                VideoSink(out.video_name, out.video_fourcc, out.draw_tentative),
                maxsize=out.async_queue,
                policy=policy,
            )
        )
    if out_dir is not None and (out.jsonl or out.mot):
        sinks.append(
            AsyncSink(FilesSink(jsonl=out.jsonl, mot=out.mot), maxsize=out.async_queue, policy=policy)
        )
    if cfg.zenoh.enabled:
        from app.sinks.zenoh_sink import ZenohSink

        sinks.append(ZenohSink(cfg.zenoh))
    sinks.extend(build_ground_sinks(cfg, out_dir, live, simulated))
    return sinks


def build_ground_sinks(cfg: AppConfig, out_dir: Path | None, live: bool, simulated: bool) -> list[Sink]:
    """The ground-station outputs: the RTP/UDP stream, run.mcap and the Foxglove live view."""
    from app.sinks.stream_sink import build_stream_sink, stream_wanted

    sinks: list[Sink] = []
    if stream_wanted(cfg.stream, live, simulated):
        sinks.append(build_stream_sink(cfg.stream, live, cfg.outputs.draw_tentative))
    fox = cfg.foxglove
    if (fox.mcap and out_dir is not None) or fox.websocket:
        from app.sinks.foxglove_sink import build_foxglove_sinks

        sinks.extend(build_foxglove_sinks(fox, out_dir, live))
    return sinks


def stream_advert(sinks: list[Sink], thermal: bool):
    """A function giving the current VIDEO_STREAM_INFORMATION advert of the stream sink among ``sinks``.

    A function, not a value: the coded size and whether the stream still runs are known later.
    None without a stream sink (or with ``stream.advertise`` off).
    """
    for s in sinks:
        inner = getattr(s, "inner", s)
        if hasattr(inner, "advert") and getattr(inner.cfg, "advertise", False):
            return lambda: inner.advert(thermal)
    return None


def sink_reports(sinks: list[Sink]) -> tuple[dict[str, dict], dict[str, list[float]]]:
    """Each reporting sink's counts (summary ``sinks``) and its stage timings (per-stage table rows)."""
    reports: dict[str, dict] = {}
    stages: dict[str, list[float]] = {}
    for s in sinks:
        inner = getattr(s, "inner", s)
        if hasattr(inner, "report"):
            reports[s.name] = inner.report()
        if hasattr(inner, "stage_timings"):
            stages.update(inner.stage_timings())
    return reports, stages


def sink_drops(sinks: list[Sink]) -> dict[str, int]:
    """Results each sink discarded because it could not keep up (each sink kind counts in its own field)."""
    out = {}
    for s in sinks:
        n = getattr(s, "dropped", None)
        if n is None:
            n = getattr(s, "queue_dropped", None)
        if n is None and hasattr(s, "bridge"):
            n = s.bridge.counters.get("frames_dropped", 0)
        out[s.name] = int(n or 0)
    return out


def sinks_stopped(sinks: list[Sink]) -> dict[str, dict[str, str]]:
    """Sinks stopped by a fatal write error (a full disk): name -> {"error", "path"}."""
    return {s.name: dict(s.stopped) for s in sinks if getattr(s, "stopped", None)}


def sink_errors(sinks: list[Sink]) -> dict[str, str]:
    """What failed in each sink that had failures, one line per sink, for the summary's warnings.

    Only sinks that count their failures (:class:`AsyncSink`) report here; one that failed on every
    frame (a video it could not write) would otherwise end the run with no trace in the summary.
    """
    out = {}
    for s in sinks:
        n = int(getattr(s, "errors", 0) or 0)
        if n:
            first = getattr(s, "first_error", None) or "failed"
            out[s.name] = first if n == 1 else f"{first}; {n - 1} more failures"
    return out
