"""Latency of the detector: batch-1 ``detect()`` (resize + onnxruntime + decode) at given frame sizes."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from perception.detection.config import DetectorConfig
from perception.detection.onnx_detector import build_detector
from perception.types import CameraIntrinsics, Frame, Modality


def measure_latency(
    model_path: str | Path,
    sizes: list[tuple[int, int]] | None = None,
    modalities: tuple[Modality, ...] = ("rgb", "ir"),
    runs: int = 50,
    warmup: int = 5,
    threads: int = 2,
    cfg: DetectorConfig | None = None,
) -> list[dict]:
    """Median/p90 milliseconds of ``detect()`` per frame size and modality.

    Args:
        model_path: the ONNX model.
        sizes: frame sizes as (width, height); default 360x360 and 640x512.
        modalities: each uses its input scale from the config (RGB 0.5, IR 1.0 by default).
        runs: timed calls per row after ``warmup`` untimed ones.
        threads: onnxruntime intra-op threads.
        cfg: detector config (model path and threads are overridden).

    Returns:
        One dict per (size, modality): frame, modality, input (model input WxH), median_ms, p90_ms, min_ms
        (the least disturbed run: on a shared machine the closest to an idle one's median), runs.
    """
    sizes = sizes or [(360, 360), (640, 512)]
    base = (cfg or DetectorConfig()).model_dump()
    base.update(
        model=str(Path(model_path).resolve()),
        model_ir=None,
        threads=threads,
        providers=["CPUExecutionProvider"],
    )
    rows = []
    rng = np.random.default_rng(0)
    for modality in modalities:
        det = build_detector(DetectorConfig(**base), modality)
        for w, h in sizes:
            frame = _noise_frame(rng, w, h, modality)
            timing = time_calls(det.detect, frame, runs, warmup)
            iw, ih = det.input_size(w, h) if hasattr(det, "input_size") else (w, h)
            rows.append(
                {"frame": f"{w}x{h}", "modality": modality, "input": f"{iw}x{ih}", **timing, "runs": runs}
            )
    return rows


def time_calls(fn: Callable[[Any], object], arg: Any, runs: int, warmup: int) -> dict[str, float]:
    """Call ``fn(arg)`` ``warmup`` times untimed, then ``runs`` times; median, p90 and min milliseconds.

    The minimum is the least disturbed call: on a shared machine the closest to an idle one's median.
    """
    for _ in range(warmup):
        fn(arg)
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn(arg)
        times.append((time.perf_counter() - t0) * 1000.0)
    return _stats(times)


def _stats(times_ms: list[float]) -> dict[str, float]:
    """Median, p90 and min of call times in ms."""
    return {
        "median_ms": float(np.median(times_ms)),
        "p90_ms": float(np.percentile(times_ms, 90)),
        "min_ms": float(np.min(times_ms)),
    }


def _noise_frame(rng: np.random.Generator, w: int, h: int, modality: Modality) -> Frame:
    """A ``w`` x ``h`` frame of uniform noise (the detector's cost does not depend on the content)."""
    img = rng.integers(0, 255, (h, w, 3), dtype=np.uint8)
    return Frame(
        image=img, timestamp=0.0, seq=0, modality=modality, intrinsics=CameraIntrinsics.from_hfov(w, h, 0.6)
    )


def measure_interleaved(
    model_paths: dict[str, str | Path],
    size: tuple[int, int],
    modality: Modality,
    runs: int = 50,
    warmup: int = 5,
    threads: int = 2,
    cfg: DetectorConfig | None = None,
) -> dict[str, dict[str, float]]:
    """Median/p90/min ms of ``detect()`` for several models on one frame, their calls alternating.

    On a shared machine the load drifts over seconds; timing the models in turn, one call each, gives
    every model the same share of that drift, where one model's runs after another's would not.
    """
    base = (cfg or DetectorConfig()).model_dump()
    base.update(model_ir=None, threads=threads, providers=["CPUExecutionProvider"])
    frame = _noise_frame(np.random.default_rng(0), *size, modality)
    dets = {
        name: build_detector(DetectorConfig(**{**base, "model": str(Path(p).resolve())}), modality)
        for name, p in model_paths.items()
    }
    for det in dets.values():
        for _ in range(warmup):
            det.detect(frame)
    times: dict[str, list[float]] = {name: [] for name in dets}
    for _ in range(runs):
        for name, det in dets.items():
            t0 = time.perf_counter()
            det.detect(frame)
            times[name].append((time.perf_counter() - t0) * 1000.0)
    return {name: _stats(t) for name, t in times.items()}


def format_table(rows: list[dict]) -> str:
    """Markdown table of :func:`measure_latency` rows."""
    lines = ["| frame | modality | model input | median ms | p90 ms | min ms |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['frame']} | {r['modality']} | {r['input']} | {r['median_ms']:.1f} | {r['p90_ms']:.1f} "
            f"| {r.get('min_ms', float('nan')):.1f} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("model", nargs="?", default="models/detector/eyeinsky_det.onnx")
    ap.add_argument("--flip-tta", action="store_true", help="with the mirrored-frame test-time augmentation")
    ap.add_argument("--runs", type=int, default=50)
    args = ap.parse_args()
    tta = DetectorConfig(flip_tta_rgb=args.flip_tta, flip_tta_ir=args.flip_tta)
    print(format_table(measure_latency(args.model, runs=args.runs, cfg=tta)))
