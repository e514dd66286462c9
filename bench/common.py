"""Shared pieces of the benchmarks: tables, result files, machine description, sim runs in memory."""

from __future__ import annotations

import json
import os
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from app.config import AppConfig
from app.runtime.loop import run_loop
from app.runtime.pipeline import Pipeline
from app.sinks.files_sink import reportable
from app.sources.base import FrameSource, SourceItem
from perception.detection.cpu_features import INT8_DOT_FLAGS, cpu_flags
from perception.types import CLASS_NAMES, FrameResult, GTObject, Track

DEFAULT_OUT = Path("runs") / "bench"


def machine() -> str:
    """One line naming the CPU the numbers were measured on."""
    name = platform.processor() or platform.machine()
    try:
        text = Path("/proc/cpuinfo").read_text()
        for line in text.splitlines():
            if line.startswith("model name"):
                name = line.split(":", 1)[1].strip()
                break
        flags = cpu_flags(text)
        simd = "AVX-512" if "avx512f" in flags else ("AVX2" if "avx2" in flags else "")
        # Which detector runs, and how fast, hangs on 8-bit dot-product instructions (the int8 model
        # took ~9 ms a frame with AMX, 48 ms without VNNI; perception/detection/cpu_features.py).
        dot = [label for f, label in INT8_DOT_FLAGS.items() if f in flags]
        simd = " ".join([simd, *dot]) if simd else " ".join(dot)
        simd += "" if dot or not simd else " (no VNNI)"
    except OSError:
        simd = ""
    return f"{os.cpu_count()}-core {simd + ' ' if simd else ''}CPU ({name})"


def md_table(headers: list[str], rows: list[list[Any]]) -> str:
    """A GitHub markdown table; floats get 2 decimals."""

    def cell(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.2f}"
        return "-" if v is None else str(v)

    out = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    out += ["| " + " | ".join(cell(v) for v in r) + " |" for r in rows]
    return "\n".join(out)


def load_average() -> str:
    """The 1/5/15-minute load average: numbers from a busy shared machine need it beside them."""
    try:
        return "load average " + ", ".join(f"{v:.1f}" for v in os.getloadavg())
    except OSError:
        return "load average unknown"


def write_result(out_dir: Path, name: str, data: dict[str, Any], markdown: str) -> dict[str, Path]:
    """``<out>/<name>.json`` and ``<out>/<name>.md``; returns both paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    js, md = out_dir / f"{name}.json", out_dir / f"{name}.md"
    stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    head = {"machine": machine(), "load": load_average(), "date": stamp}
    js.write_text(json.dumps({**head, **data}, indent=2, default=float))
    md.write_text(f"{markdown}\n\nMachine: {machine()}; {load_average()} at the end of the run.\n")
    return {"json": js, "markdown": md}


def track_boxes(frame: int, tracks: list[Track]) -> list:
    """The reportable tracks of one frame as evaluation boxes (what the track files would hold)."""
    from evaluation import EvalBox

    return [
        EvalBox(
            frame=frame,
            track_id=t.track_id,
            box=tuple(float(v) for v in t.box),
            score=float(t.score),
            label=t.label,
            distance_m=None if t.range is None else float(t.range.range_m),
        )
        for t in tracks
        if reportable(t)
    ]


class CollectSink:
    """Keeps every frame's reportable tracks and raw detections in memory as evaluation boxes."""

    name = "collect"

    def __init__(self) -> None:
        from evaluation import EvalBox

        self._box = EvalBox
        self.tracks: list = []
        self.range_sigma: dict[tuple[int, int], float] = {}  # (frame, track id) -> range 1-sigma, m
        self.detections: list = []
        self.frames = 0

    def open(self, ctx) -> None:
        pass

    def write(self, r: FrameResult) -> None:
        f = r.frame.seq
        self.frames = max(self.frames, f + 1)
        self.tracks.extend(track_boxes(f, r.tracks))
        for t in r.tracks:
            if t.range is not None and reportable(t):
                self.range_sigma[(f, t.track_id)] = float(t.range.sigma_m)
        for k, d in enumerate(r.detections):
            label = (
                CLASS_NAMES[d.class_id]
                if d.class_id is not None and 0 <= d.class_id < len(CLASS_NAMES)
                else None
            )
            self.detections.append(
                self._box(
                    frame=f, track_id=k, box=tuple(float(v) for v in d.box), score=float(d.score), label=label
                )
            )

    def close(self) -> None:
        pass


@dataclass
class SimRun:
    """One pipeline pass over a simulated sequence, ready for :func:`evaluate_sequences`."""

    name: str
    gt: Any
    pred: Any
    detections: Any
    summary: dict[str, Any] = field(default_factory=dict)
    range_sigma: dict[tuple[int, int], float] = field(default_factory=dict)


def run_sequence(
    cfg: AppConfig, source: FrameSource, pipeline: Pipeline, name: str, meta: dict[str, Any] | None = None
) -> SimRun:
    """Run ``pipeline`` over ``source`` (which carries GT) and collect GT, tracks and detections."""
    from evaluation import Sequence, sequence_from_gt_objects

    gt: list[GTObject] = []

    def on_item(item: SourceItem) -> None:
        gt.extend(item.gt or [])

    sink = CollectSink()
    try:
        stats = run_loop(source, pipeline, [sink], on_item=on_item, max_frames=cfg.runtime.max_frames)
    finally:
        source.close()
        pipeline.close()  # its ego-motion worker thread
    n = stats.frames
    return SimRun(
        name=name,
        gt=sequence_from_gt_objects(name, gt, num_frames=n, meta=meta),
        pred=Sequence(name, sink.tracks, num_frames=n),
        detections=Sequence(name, sink.detections, num_frames=n),
        summary=stats.summary(),
        range_sigma=sink.range_sigma,
    )
