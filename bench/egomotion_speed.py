"""Time the ego-motion estimator per mode at a given resolution and check its accuracy.

Run ``python -m bench.egomotion_speed [--size 360] [--frames 100]``. Frames are a
textured scene seen by a camera that yaws/pitches (IMU rotation) and drifts a few pixels (what
only flow can see); the corner error is against the true homography.
"""

from __future__ import annotations

import argparse
import math
import time

import cv2
import numpy as np

from perception.egomotion import EgoMotionConfig, EgoMotionEstimator
from perception.egomotion.estimator import corner_disagreement
from perception.egomotion.synthetic import textured_background, translation, view
from perception.geometry.rotations import camera_rotation, rotation_homography
from perception.types import Attitude, CameraIntrinsics, Frame


def measure(mode: str, size: int, num_frames: int, seed: int = 0) -> dict[str, float]:
    """Wall/CPU time per update (ms), median corner error (px) and the share of each cue.

    CPU is process time (all threads, OpenCV's workers included); on a shared machine wall time
    also counts waiting for a core.
    """
    rng = np.random.default_rng(seed)
    intr = CameraIntrinsics.from_hfov(size, size, 0.6)
    canvas = textured_background(rng, 2 * size, 2 * size)
    est = EgoMotionEstimator(EgoMotionConfig(mode=mode))
    to_canvas = translation(-size / 2, -size / 2)
    R_prev = None  # noqa: N806
    walls, cpus, errs, sources = [], [], [], []
    drift = np.eye(3)
    for k in range(num_frames):
        t = k / 30.0
        att = Attitude(t, roll=0.0, pitch=math.radians(2.0 * math.sin(t)), yaw=math.radians(20.0 * t))
        R = camera_rotation(att)  # noqa: N806
        h_rot = np.eye(3) if R_prev is None else rotation_homography(intr.K, R_prev, R)
        step = translation(*rng.normal(0.0, 1.5, 2))
        drift = step @ h_rot @ drift
        # Re-centre the view on the canvas every 30 frames to stay inside it.
        if k % 30 == 0:
            drift = np.eye(3)
            est.reset()
        img = cv2.cvtColor(view(canvas, drift @ to_canvas, size, size), cv2.COLOR_GRAY2BGR)
        frame = Frame(img, t, k, "rgb", intr)
        t0, c0 = time.perf_counter(), time.process_time()
        h = est.update(frame, att)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
        if k % 30 != 0:
            errs.append(corner_disagreement(h.matrix, step @ h_rot, size, size))
            sources.append(h.source)
        R_prev = R  # noqa: N806
    w, c = np.array(walls[5:]) * 1e3, np.array(cpus[5:]) * 1e3
    out = {
        "wall_ms_median": float(np.median(w)),
        "wall_ms_p95": float(np.percentile(w, 95)),
        "cpu_ms_median": float(np.median(c)),
        "corner_err_px_median": float(np.median(errs)),
    }
    for s in ("imu", "flow", "imu+flow", "identity"):
        out[f"share_{s}"] = sources.count(s) / max(len(sources), 1)
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=360)
    ap.add_argument("--frames", type=int, default=90)
    args = ap.parse_args(argv)
    print(f"ego-motion at {args.size}x{args.size}, {args.frames} frames, 20 deg/s yaw + 1.5 px/frame drift")
    for mode in ("imu", "flow", "imu+flow"):
        r = measure(mode, args.size, args.frames)
        shares = ", ".join(f"{k[6:]} {v:.0%}" for k, v in r.items() if k.startswith("share_") and v > 0)
        print(
            f"{mode:<9} wall median {r['wall_ms_median']:.2f} ms (p95 {r['wall_ms_p95']:.2f}), "
            f"CPU {r['cpu_ms_median']:.2f} ms, corner error median {r['corner_err_px_median']:.2f} px; "
            f"cues: {shares}"
        )


if __name__ == "__main__":
    main()
