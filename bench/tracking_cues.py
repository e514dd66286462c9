"""Measure the tracker: ID switches with IoU-only vs IoU + centre-distance cost, and update time.

Run ``python -m bench.tracking_cues [--seeds 4] [--targets 8]``. The scene is a static
camera with small (3-8 px) manoeuvring targets, jittery boxes and 10 % missed detections.
"tracked %" is the share of target-frames covered by an output track; IDSW/1k is ID switches per
1000 tracked target-frames.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from perception.tracking import ByteTracker, TrackerConfig
from perception.tracking.synthetic import IdStats, count_id_switches, small_target_scenario
from perception.types import Homography


def id_stats(cost: str, seeds: int, n_targets: int, speed: float) -> IdStats:
    """Summed identity statistics over ``seeds`` random scenes."""
    total = IdStats(0, 0, 0, 0)
    for seed in range(seeds):
        frames = small_target_scenario(n_targets=n_targets, speed_px_s=speed, seed=seed)
        tracker = ByteTracker(TrackerConfig(cost=cost))
        outs = [tracker.update(f.detections, None, f.timestamp) for f in frames]
        s = count_id_switches(frames, outs)
        total = IdStats(
            total.id_switches + s.id_switches,
            total.distinct_ids + s.distinct_ids,
            total.matched + s.matched,
            total.gt_total + s.gt_total,
        )
    return total


def update_time_ms(n_targets: int = 50, num_frames: int = 200) -> tuple[float, float, float]:
    """Tracker update time with ``n_targets`` targets: wall median, wall p95, CPU median (ms).

    The CPU (process) time is printed too because on a shared machine wall time includes waiting
    for a core.
    """
    frames = small_target_scenario(n_targets=n_targets, num_frames=num_frames, speed_px_s=30.0, seed=1)
    tracker = ByteTracker()
    H = Homography(np.array([[1.0, 0.002, 3.0], [-0.002, 1.0, -1.0], [0.0, 0.0, 1.0]]), "imu")  # noqa: N806
    wall, cpu = [], []
    for f in frames:
        t0, c0 = time.perf_counter(), time.process_time()
        tracker.update(f.detections, H, f.timestamp)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    w, c = np.array(wall[10:]) * 1e3, np.array(cpu[10:]) * 1e3
    return float(np.median(w)), float(np.percentile(w, 95)), float(np.median(c))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--targets", type=int, default=8)
    ap.add_argument("--speed", type=float, default=60.0, help="mean target speed, px/s at 15 fps")
    args = ap.parse_args(argv)
    print(f"small-target scene: {args.targets} targets x {args.seeds} seeds, 300 frames, {args.speed} px/s")
    print(f"{'cost':<14}{'ID switches':>12}{'track IDs':>11}{'GT IDs':>8}{'tracked %':>11}{'IDSW/1k':>9}")
    for cost in ("iou", "iou+distance"):
        s = id_stats(cost, args.seeds, args.targets, args.speed)
        print(
            f"{cost:<14}{s.id_switches:>12}{s.distinct_ids:>11}{args.targets * args.seeds:>8}"
            f"{100.0 * s.matched / max(s.gt_total, 1):>10.1f}%"
            f"{1000.0 * s.id_switches / max(s.matched, 1):>9.1f}"
        )
    med, p95, cpu = update_time_ms()
    print(
        f"tracker update, 50 targets (with a homography warp): wall median {med:.3f} ms, "
        f"p95 {p95:.3f} ms; CPU median {cpu:.3f} ms"
    )


if __name__ == "__main__":
    main()
