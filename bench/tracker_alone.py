"""The tracker alone, called back to back on ``bench targets``' scene: its own cost, without the
classifier and the frame drawing that run between its calls in ``bench targets``.

Prints per target count the wall p50, the thread CPU mean and p50 per frame in µs (best of the
repetitions: on a shared machine CPU time is inflated less than wall time) and a hash of every
frame's output tracks, so two trees can be compared for speed and for identical results::

    python -m bench.tracker_alone --targets 1,20,50 --reps 5

``--steps`` times each step of ``ByteTracker.update`` as well (perf_counter around each step
method, medians over the frames; the timers add their own ~1 µs per call).

``--frames-only N`` runs N frames after the warm-up without timing, for an instruction count that
load does not move (the difference of two such runs is the cost of the extra frames)::

    valgrind --tool=cachegrind --cache-sim=no python -m bench.tracker_alone --targets 20 --frames-only 40 \
        --scene-frames 50   # and again with --frames-only 0 --scene-frames 50
"""

from __future__ import annotations

import argparse
import hashlib
import pickle
import time

import numpy as np

from app.config import load_app_config
from bench.common import md_table
from bench.targets import _scene
from perception.tracking import ByteTracker
from perception.tracking.appearance import box_contrast
from perception.types import Homography

WARMUP = 10  # frames excluded from the timings: the tracks are still being confirmed
# ByteTracker's step methods, in the order update calls them, and the Kalman steps inside them.
STEPS = (
    ("_split", "split"),
    ("_predict", "1 predict"),
    ("_warp", "2 warp + cues"),
    ("_associate_high", "3 high"),
    ("_associate_low", "4 low"),
    ("_associate_tentative", "5 tentative"),
    ("_update_matched", "6 update"),
    ("_handle_unmatched", "6 unmatched"),
    ("_births_and_deaths", "7 births"),
    ("_outputs", "outputs"),
)


def scene(n: int, frames: int, seed: int = 0) -> list:
    """Detections of each frame of ``bench targets``' scene, with their looks, as the pipeline feeds."""
    out = []
    for img, dets in _scene(np.random.default_rng(seed), n, 640, 512, frames):
        for d in dets:
            d.embedding = box_contrast(img, d.box)
        out.append(dets)
    return out


def run_once(cfg, frames: list, timed: bool = True) -> tuple[list[float], list[float], str]:
    """One pass of a fresh tracker: per-frame wall and CPU seconds (after the warm-up) and the hash."""
    tracker, still = ByteTracker(cfg), Homography.identity()
    wall, cpu, rows = [], [], []
    for i, dets in enumerate(frames):
        c0 = time.thread_time()
        t0 = time.perf_counter()
        tracks = tracker.update(dets, still, i / 30.0, (640, 512))
        t1 = time.perf_counter()
        c1 = time.thread_time()
        if timed and i >= WARMUP:
            wall.append(t1 - t0)
            cpu.append(c1 - c0)
        rows.append([(t.track_id, t.state.name, t.box.tolist(), t.score, t.velocity) for t in tracks])
    return wall, cpu, hashlib.sha1(pickle.dumps(rows)).hexdigest()[:12]


def timed_steps(tracker: ByteTracker) -> dict[str, list[float]]:
    """Wrap the tracker's step methods (and its filter's predict and update) with wall timers; returns
    the per-call seconds of each step, appended as the tracker runs."""
    times: dict[str, list[float]] = {}

    def wrap(obj, attr: str, label: str) -> None:
        fn, acc = getattr(obj, attr), times.setdefault(label, [])

        def timed(*a, **k):
            t0 = time.perf_counter()
            r = fn(*a, **k)
            acc.append(time.perf_counter() - t0)
            return r

        setattr(obj, attr, timed)

    for attr, label in STEPS:
        wrap(tracker, attr, label)
    wrap(tracker.kf, "predict", "  Kalman predict")
    wrap(tracker.kf, "update", "  Kalman update")
    return times


def step_table(cfg, frames: list, reps: int) -> list[list]:
    """Per step: the median µs per frame over the timed frames (best of ``reps`` passes)."""
    best: dict[str, float] = {}
    for _ in range(reps):
        tracker, still = ByteTracker(cfg), Homography.identity()
        times = timed_steps(tracker)
        for i, dets in enumerate(frames):
            if i == WARMUP:
                for v in times.values():
                    v.clear()
            tracker.update(dets, still, i / 30.0, (640, 512))
        for label, v in times.items():
            per_frame = np.array(v).reshape(len(frames) - WARMUP, -1).sum(axis=1) if v else np.zeros(1)
            best[label] = min(best.get(label, np.inf), float(np.median(per_frame)))
    return [[label, round(us * 1e6, 1)] for label, us in best.items()]


def main(argv: list[str] | None = None) -> int:
    """Command line (see the module docstring)."""
    p = argparse.ArgumentParser(prog="python -m bench.tracker_alone", description=__doc__.split("\n\n")[0])
    p.add_argument("--targets", default="1,20,50", help="comma-separated target counts")
    p.add_argument("--frames", type=int, default=150, help="timed frames per pass")
    p.add_argument("--reps", type=int, default=5, help="passes per count (best of them reported)")
    p.add_argument("--frames-only", type=int, metavar="N", help="untimed: N frames after the warm-up")
    p.add_argument(
        "--scene-frames",
        type=int,
        metavar="K",
        help="with --frames-only: draw K frames of the scene whatever N is (two counts then differ by "
        "the tracker's frames alone, not by the drawing)",
    )
    p.add_argument("--steps", action="store_true", help="also time each step of the update")
    args = p.parse_args(argv)
    cfg = load_app_config(None, {"runtime": {"progress": False}}).tracker
    counts = [int(c) for c in args.targets.split(",")]
    if args.frames_only is not None:
        for n in counts:
            frames = scene(n, max(WARMUP + args.frames_only, args.scene_frames or 0))
            run_once(cfg, frames[: WARMUP + args.frames_only], timed=False)
        return 0
    rows = []
    for n in counts:
        frames = scene(n, WARMUP + args.frames)
        runs = [run_once(cfg, frames) for _ in range(args.reps)]
        wall = min(float(np.median(w)) for w, _, _ in runs)
        cpu_mean = min(float(np.mean(c)) for _, c, _ in runs)
        cpu_p50 = min(float(np.median(c)) for _, c, _ in runs)
        rows.append([n, *(round(v * 1e6) for v in (wall, cpu_mean, cpu_p50)), runs[0][2]])
    print(f"## Tracker alone, back to back (µs per frame, {args.frames} frames, best of {args.reps})\n")
    print(md_table(["targets", "wall p50", "CPU mean", "CPU p50", "tracks hash"], rows))
    if args.steps:
        for n in counts:
            print(f"\n## Steps at {n} targets (µs per frame, wall p50, best of {args.reps}; timers on)\n")
            print(md_table(["step", "µs"], step_table(cfg, scene(n, WARMUP + args.frames), args.reps)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
