"""Accuracy of the whole pipeline on the real validation clips (drone-detection-dataset, held out by clip).

Each validation clip (``real_footage.split_clips``, never trained on) runs through ``eyeinsky run``'s
pipeline (``configs/default.yaml``, the real camera's, unless another config is given) for its first
``duration_s`` seconds; detection, tracking and per-track classification are scored against the
clip's labels (track ids linked by ``real_footage.link_tracks``), per sensor and per class, in the
thesis's table layout (4.5-4.8) plus the classification columns.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from app.config import AppConfig
from app.runtime.build import build_pipeline
from bench.common import SimRun, md_table, run_sequence
from bench.compressed_source import H264Source, JpegSource

HEAD = [
    "sensor",
    "class",
    "clips",
    "frames",
    "Recall",
    "Precision",
    "F1",
    "AP50",
    "HOTA",
    "DetA",
    "AssA",
    "IDF1",
    "IDSW",
    "IDs",
    "GT IDs",
    "cls macro-F1/track",
    "cls acc/track",
]


def run_clips(
    cfg: AppConfig,
    clips: list,
    duration_s: float | None,
    on_pipeline=None,
    jpeg_quality: int | None = None,
    h264_kbps: int | None = None,
) -> list[SimRun]:
    """One :class:`SimRun` per clip, ground truth cut to the frames the pipeline saw
    (``on_pipeline(name, pipeline)``: called before each clip runs, e.g. to wrap a stage; with
    ``jpeg_quality`` every frame is JPEG-compressed first, as an MJPEG camera stream delivers it; with
    ``h264_kbps`` it goes through a live H.264 encoder at that bitrate, as an RTP/RTSP camera's does)."""
    from app.sources.video_source import VideoFileSource
    from evaluation.real_clips import clip_sequence
    from evaluation.sequences import Sequence

    runs = []
    for clip in clips:
        frames = None if duration_s is None else max(1, int(round(duration_s * clip.fps)))
        run_cfg = cfg.model_copy(update={"runtime": cfg.runtime.model_copy(update={"max_frames": frames})})
        src = VideoFileSource(clip.video_path, clip.modality)
        if jpeg_quality is not None:
            src = JpegSource(src, jpeg_quality)
        if h264_kbps is not None:
            src = H264Source(src, h264_kbps)
        pipeline = build_pipeline(run_cfg, clip.modality)
        if on_pipeline is not None:
            on_pipeline(clip.name, pipeline)
        run = run_sequence(run_cfg, src, pipeline, clip.name, {})
        gt = clip_sequence(clip)
        n = run.pred.num_frames
        run.gt = Sequence(clip.name, [b for b in gt.boxes if b.frame < n], num_frames=n, meta=gt.meta)
        runs.append(run)
    return runs


def _row(sensor: str, cls: str, runs: list[SimRun], min_score: float) -> list[Any]:
    from evaluation import evaluate_sequences

    rep = evaluate_sequences(
        {r.name: r.gt for r in runs},
        {r.name: r.pred for r in runs},
        tasks=("detection", "tracking", "classification"),
        detections={r.name: r.detections for r in runs},
        track_label="last",
        min_score=min_score,
    )
    d, t, c = rep.detection.overall, rep.tracking.overall, rep.classification.per_track
    frames = sum(r.pred.num_frames for r in runs)
    return [
        sensor,
        cls,
        len(runs),
        frames,
        d.centre.recall,
        d.centre.precision,
        d.iou.f1,
        d.ap50,
        100 * t.hota,
        100 * t.deta,
        100 * t.assa,
        100 * t.idf1,
        t.idsw,
        t.ids,
        t.gt_ids,
        c.macro_f1 if cls == "all" else None,
        c.accuracy,
    ]  # one true class per row: macro-F1 moot


def run(
    cfg: AppConfig,
    duration_s: float | None = 3.0,
    sensors: tuple[str, ...] = ("IR", "RGB"),
    root: Path | None = None,
    limit: int = 0,
    jpeg_quality: int | None = None,
    h264_kbps: int | None = None,
) -> tuple[dict[str, Any], str]:
    """Every validation clip of ``sensors``; a row per sensor and per (sensor, class); with
    ``jpeg_quality`` / ``h264_kbps``, every frame through that codec first (:func:`run_clips`)."""
    from evaluation import real_footage as rf

    _, val = rf.split_clips(rf.read_manifest(root))
    thr = cfg.tracker.high_thresh  # detection P/R/F1 count what the tracker calls a confident detection
    rows = []
    for sensor in sensors:
        clips = sorted((c for c in val if c.sensor == sensor), key=lambda c: c.name)[: limit or None]
        if not clips:
            continue
        runs = run_clips(cfg, clips, duration_s, jpeg_quality=jpeg_quality, h264_kbps=h264_kbps)
        rows.append(_row(sensor, "all", runs, thr))
        by_class: dict[str, list[SimRun]] = {}
        for clip, r in zip(clips, runs, strict=True):
            by_class.setdefault(clip.cls.lower(), []).append(r)
        rows += [_row(sensor, k, v, thr) for k, v in sorted(by_class.items())]
    span = "whole clips" if duration_s is None else f"first {duration_s:g} s of each"
    if jpeg_quality is not None:
        span += f", every frame JPEG-compressed at quality {jpeg_quality}"
    if h264_kbps is not None:
        span += f", every frame through a live H.264 encoder at {h264_kbps} kbit/s"
    md = (
        f"## Real validation clips ({span}; drone-detection-dataset, held out by clip)\n\n"
        f"Recall/Precision: the thesis's 3 px centre rule on the detections scored >= {thr:g} (the "
        "tracker's high threshold); F1 at IoU 0.5 on the same; AP50 over all scores; tracking on reported "
        "tracks; classification: the last (locked) label of each predicted track matched to a GT track.\n\n"
        + md_table(HEAD, rows)
    )
    data = {
        "duration_s": duration_s,
        "jpeg_quality": jpeg_quality,
        "h264_kbps": h264_kbps,
        "rows": [dict(zip(HEAD, r, strict=True)) for r in rows],
    }
    return data, md
