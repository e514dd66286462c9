"""Cost of tracking, classification and geometry versus the number of targets in view.

Synthetic detections (targets moving across a 640x512 sky, positions jittered by a pixel) go
through the real tracker, track classifier and geometry; the detector and ego-motion are left
out because their cost does not depend on the number of targets. The tracker gets what the
pipeline gives it: each detection's look (box contrast, computed before the track stage as in the
pipeline) and the frame size.
"""

from __future__ import annotations

import time
from typing import Any

import cv2
import numpy as np

from app.config import AppConfig
from app.runtime.build import NoClassifier, build_classifier
from app.runtime.stats import latency_stats
from bench.common import md_table
from perception.types import Attitude, CameraIntrinsics, Detection, Frame, Homography, VehiclePosition

COUNTS = (1, 5, 20, 50)


def _scene(rng: np.random.Generator, n: int, w: int, h: int, frames: int):
    """Per frame: the image (targets drawn as dark blobs) and the detections."""
    pos = rng.uniform([20, 20], [w - 40, h - 40], size=(n, 2))
    vel = rng.uniform(-3, 3, size=(n, 2))
    size = rng.uniform(8, 24, size=n)
    sky = np.tile(np.linspace(200, 150, h, dtype=np.float32)[:, None, None], (1, w, 3)).astype(np.uint8)
    for _ in range(frames):
        pos += vel
        for k in range(2):
            hi = (w if k == 0 else h) - size - 2
            out = (pos[:, k] < 2) | (pos[:, k] > hi)
            vel[out, k] *= -1
            pos[:, k] = np.clip(pos[:, k], 2, hi)
        img = sky.copy()
        dets = []
        for (x, y), s in zip(pos, size, strict=True):
            cv2.ellipse(
                img, (int(x + s / 2), int(y + s / 4)), (int(s / 2), int(s / 4)), 0, 0, 360, (40, 40, 40), -1
            )
            j = rng.normal(0, 0.7, 4)
            dets.append(Detection(np.array([x, y, x + s, y + s / 2]) + j, float(rng.uniform(0.6, 0.95))))
        yield img, dets


def bench_count(
    cfg: AppConfig,
    n: int,
    frames: int = 150,
    width: int = 640,
    height: int = 512,
    modality: str = "rgb",
    seed: int = 0,
) -> dict[str, Any]:
    """Per-stage ms for ``n`` targets (first 10 frames excluded: tracks are still being confirmed)."""
    from perception.geometry import TargetGeometry
    from perception.tracking import ByteTracker
    from perception.tracking.appearance import box_contrast

    tracker = ByteTracker(cfg.tracker)
    geometry = TargetGeometry(cfg.geometry)
    classifier = build_classifier(cfg, modality)
    have_classifier = not isinstance(classifier, NoClassifier)
    K = CameraIntrinsics.from_hfov(width, height, 0.6)  # noqa: N806
    att = Attitude(0.0, 0.0, 0.05, 1.0)
    pos = VehiclePosition(0.0, 57.7, 11.9, 120.0)
    times: dict[str, list[float]] = {"track": [], "classify": [], "geometry": [], "total": []}
    # The track stage's CPU time as well: on a shared machine the wall time also counts the waits
    # for a core, which CPU time does not.
    track_cpu: list[float] = []
    rng = np.random.default_rng(seed)
    n_tracks = []
    for i, (img, dets) in enumerate(_scene(rng, n, width, height, frames + 10)):
        frame = Frame(img, i / 30.0, i, modality, K)
        for d in dets:  # as the pipeline does before its track stage: the look re-entry compares
            d.embedding = box_contrast(img, d.box)
        still = Homography.identity()  # made by the ego-motion stage, outside the track stage
        # The CPU clock is read outside the wall clock's interval: on a KVM guest one read is a
        # system call of ~5-10 us, which the track stage's wall time would otherwise include.
        c0 = time.thread_time()
        t0 = time.perf_counter()
        # The frame size, as the pipeline passes it: re-find and re-entry need it.
        tracks = tracker.update(dets, still, frame.timestamp, (width, height))
        t1 = time.perf_counter()
        c1 = time.thread_time()
        tracks = classifier.update(frame, tracks)
        t2 = time.perf_counter()
        tracks = [geometry.annotate(t, frame, att, pos) for t in tracks]
        t3 = time.perf_counter()
        if i >= 10:
            times["track"].append((t1 - t0) * 1e3)
            track_cpu.append((c1 - c0) * 1e3)
            times["classify"].append((t2 - t1) * 1e3)
            times["geometry"].append((t3 - t2) * 1e3)
            times["total"].append((t3 - t0) * 1e3)
            n_tracks.append(len(tracks))
    return {
        "targets": n,
        "frames": frames,
        "mean_tracks": float(np.mean(n_tracks)),
        "classifier": have_classifier,
        "stages_ms": {k: latency_stats(v) for k, v in times.items()},
        "track_cpu_ms": latency_stats(track_cpu),
    }


def run(cfg: AppConfig, frames: int = 150, counts=COUNTS) -> tuple[dict[str, Any], str]:
    """All target counts; returns the result dict and its markdown."""
    results = [bench_count(cfg, n, frames) for n in counts]
    rows = [
        [
            r["targets"],
            r["mean_tracks"],
            r["stages_ms"]["track"]["mean"],
            r["stages_ms"]["track"]["p50"],
            r["stages_ms"]["track"]["p99"],
            r["track_cpu_ms"]["p50"],
            *(r["stages_ms"][k][s] for k in ("classify", "geometry") for s in ("mean", "p99")),
            r["stages_ms"]["total"]["p50"],
            r["stages_ms"]["total"]["p99"],
        ]
        for r in results
    ]
    hdr = [
        "targets",
        "tracks",
        "track mean",
        "track p50",  # the mean of a loaded machine is its preemptions; the median is the code's
        "track p99",
        "track CPU p50",
        "classify mean",
        "classify p99",
        "geometry mean",
        "geometry p99",
        "total p50",
        "total p99",
    ]
    note = (
        "" if all(r["classifier"] for r in results) else "\n\n(classifier models missing: classify not timed)"
    )
    md = (
        f"## Cost vs number of targets (ms per frame, 640x512, {frames} frames, synthetic detections)\n\n"
        + md_table(hdr, rows)
        + note
    )
    return {"results": results}, md
