"""How well the small-box refinement reads the simulator's targets, against their visible extent.

``record`` renders the suite's scenarios for the given seeds, runs the simulated camera's detector with
the refinement off and keeps each frame, its raw boxes and scores, and the ground truth. ``score`` runs
``perception.detection.box_refine`` over a recording with one or more settings and prints, per setting,
the share of ground-truth boxes found at IoU >= alpha averaged over HOTA's alphas (0.05-0.95), that
share at IoU 0.5 and 0.75, and the mean IoU by the truth's longer side. The refinement is the only
thing that changes between settings, so a recording is made once and scored in seconds.

    python -m bench.box_refine_eval record --seeds 100-102 --modality rgb --out work/refine/rgb.pkl
    python -m bench.box_refine_eval score work/refine/rgb.pkl --set max_size_px=24 --set threshold_frac=0.5
"""

from __future__ import annotations

import argparse
import dataclasses
import pickle
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from common.argtypes import seed_list
from evaluation.tracking import box_ious
from perception.detection.box_refine import RefineParams, refine_boxes

ALPHAS = np.arange(0.05, 0.99, 0.05)
SIZE_BINS = ((0, 12), (12, 24), (24, 40), (40, 1e9))
MATCH_SCORE = 0.3  # detections scoring lower rarely decide a track's box


@dataclasses.dataclass
class RefineSample:
    """One rendered frame: the image, the detector's raw boxes and scores, the ground truth."""

    scenario: str
    seed: int
    index: int
    image: np.ndarray
    boxes: np.ndarray
    scores: np.ndarray
    truth: np.ndarray


def parse_seeds(text: str) -> list[int]:
    """``"100-102"`` or ``"100,105"`` -> seeds; only training seeds (100-999) are accepted."""
    seeds = seed_list(text)
    bad = [s for s in seeds if not 100 <= s <= 999]
    if bad:
        raise SystemExit(
            f"--seeds: {bad} are not training seeds (100-999); tuning and held-out seeds stay unseen"
        )
    return seeds


def record(seeds: list[int], modality: str, every: int, duration_s: float) -> list[RefineSample]:
    """Render the suite for ``seeds`` (every ``every``-th frame) and detect with refinement off."""
    from app.config import load_app_config
    from perception.detection.onnx_detector import build_detector
    from perception.types import Frame
    from sim_fixtures.scenario import SUITE_DEFAULT, get_scenario

    cfg = load_app_config(profile="sim").detector.model_copy(update={"refine_small_boxes": False})
    detector = build_detector(cfg, modality)
    key = "rgb" if modality == "rgb" else "thermal"
    out: list[RefineSample] = []
    for seed in seeds:
        for name in SUITE_DEFAULT:
            sc = get_scenario(name, seed=seed, duration_s=duration_s)
            for k in range(0, sc.num_frames, every):
                f = sc.render_frame(k, (key,))
                image = f.images[key]
                if image.ndim == 2:
                    image = np.repeat(image[:, :, None], 3, axis=2)
                dets = detector.detect(Frame(image, f.timestamp, k, modality, sc.intrinsics))
                out.append(
                    RefineSample(
                        name,
                        seed,
                        k,
                        image,
                        np.array([d.box for d in dets], np.float32).reshape(-1, 4),
                        np.array([d.score for d in dets], np.float32),
                        np.array([g.box for g in f.gt], np.float32).reshape(-1, 4),
                    )
                )
        print(f"seed {seed}: {len(out)} frames", file=sys.stderr, flush=True)
    return out


def score(samples: list[RefineSample], params: RefineParams | None) -> dict[str, float]:
    """Alpha-recall and IoU figures of ``params`` (None: the raw boxes) over ``samples``."""
    ious, sides, n_truth = [], [], 0
    for s in samples:
        n_truth += len(s.truth)
        boxes = s.boxes if params is None else refine_boxes(s.image, s.boxes, s.scores, params)
        boxes = boxes[s.scores >= MATCH_SCORE]
        if not len(s.truth) or not len(boxes):
            continue
        iou = box_ious(s.truth.astype(float), boxes.astype(float))
        for a, b in zip(*linear_sum_assignment(-iou), strict=True):
            if iou[a, b] > 0.05:
                t = s.truth[a]
                ious.append(iou[a, b])
                sides.append(max(t[2] - t[0], t[3] - t[1]))
    iou_arr, side_arr = np.array(ious), np.array(sides)
    recall = [float(np.sum(iou_arr >= a)) / max(n_truth, 1) for a in ALPHAS]
    out = {"alpha_recall": float(np.mean(recall)), "at_0.5": recall[9], "at_0.75": recall[14]}
    for lo, hi in SIZE_BINS:
        m = (side_arr >= lo) & (side_arr < hi)
        out[f"iou_{lo}-{hi if hi < 1e9 else 'up'}px"] = float(iou_arr[m].mean()) if m.any() else float("nan")
    return out


def _params(modality: str, sets: list[str]) -> RefineParams:
    from perception.detection.config import DetectorConfig

    cfg = DetectorConfig()
    base = (cfg.refine_ir if modality == "ir" else cfg.refine_rgb).params()
    changes = {}
    for item in sets:
        key, _, value = item.partition("=")
        if key not in {f.name for f in dataclasses.fields(RefineParams)}:
            raise SystemExit(f"--set {key}: not a refinement setting")
        changes[key] = type(getattr(base, key))(float(value))
    return dataclasses.replace(base, **changes)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.box_refine_eval", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record", help="render training seeds and keep the detector's raw boxes")
    r.add_argument("--seeds", default="100-102")
    r.add_argument("--modality", choices=["rgb", "ir"], default="rgb")
    r.add_argument("--every", type=int, default=8, help="keep every n-th frame")
    r.add_argument("--duration", type=float, default=8.0, help="seconds per scenario")
    r.add_argument("--out", type=Path, required=True)
    s = sub.add_parser("score", help="score the default refinement (and --set variants) on a recording")
    s.add_argument("recording", type=Path)
    s.add_argument("--set", action="append", default=[], help="KEY=VALUE over the camera's defaults")
    args = ap.parse_args(argv)
    if args.cmd == "record":
        samples = record(parse_seeds(args.seeds), args.modality, args.every, args.duration)
        tmp = args.out.with_suffix(".tmp")
        args.out.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as fh:
            pickle.dump({"modality": args.modality, "samples": samples}, fh)
        tmp.replace(args.out)  # never a torn file
        print(f"{len(samples)} frames -> {args.out}")
        return 0
    with open(args.recording, "rb") as fh:
        rec = pickle.load(fh)
    label = "defaults" + (" + " + ", ".join(args.set) if args.set else "")
    results = {"raw model boxes": score(rec["samples"], None)}
    results[label] = score(rec["samples"], _params(rec["modality"], args.set))
    keys = list(next(iter(results.values())))
    print(f"| setting | {' | '.join(keys)} |")
    print("|---" * (1 + len(keys)) + "|")
    for name, res in results.items():
        print(f"| {name} | " + " | ".join(f"{res[k]:.3f}" for k in keys) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
