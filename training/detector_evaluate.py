"""Evaluate a detector ONNX through the runtime ``Detector`` on the real VALIDATION clips (held out by clip).

Frames are decoded at their original resolution and boxes compared in original pixels (greedy IoU>=0.5
matching by score). Reports P/R/F1 at the best-F1 threshold of each modality, AP50, per distance bin.

Usage: ``python -m training.detector_evaluate models/detector/eyeinsky_det.onnx --step 10``
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from evaluation.real_footage import iter_frames, read_labels, read_manifest, split_clips
from perception.detection.config import DetectorConfig
from perception.detection.onnx_detector import build_detector
from perception.types import CameraIntrinsics, Frame
from training.detector_eval import DetectionStats


def evaluate_model(
    model_path: str | Path,
    step: int = 10,
    threads: int = 2,
    max_clips: int | None = None,
    cfg: DetectorConfig | None = None,
    modalities: tuple[str, ...] = ("ir", "rgb"),
) -> dict:
    """Per-modality results ``{"ir": {"all": {...}, "CLOSE": {...}, ...}, "rgb": {...}}``."""
    base = (cfg or DetectorConfig()).model_dump()
    base.update(
        model=str(Path(model_path).resolve()),
        model_ir=None,
        threads=threads,
        providers=["CPUExecutionProvider"],
        score_threshold=0.05,
        # The file named is the file scored: precision.json would swap in its twin on some CPUs.
        precision="as_given",
    )
    _, val = split_clips(read_manifest())
    results: dict = {}
    for modality, sensor in (("ir", "IR"), ("rgb", "RGB")):
        if modality not in modalities:
            continue
        det = build_detector(DetectorConfig(**base), modality)
        per_bin: dict[str, DetectionStats] = {}
        clips = [c for c in val if c.sensor == sensor][:max_clips]
        t_inf, n_inf = 0.0, 0
        for clip in clips:
            labels = read_labels(clip)
            for fi, img in iter_frames(clip, step):
                frame = Frame(
                    image=img,
                    timestamp=fi / clip.fps,
                    seq=fi,
                    modality=modality,
                    intrinsics=CameraIntrinsics.from_hfov(img.shape[1], img.shape[0], 0.6),
                )
                t0 = time.perf_counter()
                dets = det.detect(frame)
                t_inf += time.perf_counter() - t0
                n_inf += 1
                gt = np.asarray([b for _, b in labels.get(fi, [])], np.float32).reshape(-1, 4)
                boxes = np.asarray([d.box for d in dets], np.float32).reshape(-1, 4)
                scores = np.asarray([d.score for d in dets], np.float32)
                per_bin.setdefault(clip.distance_bin, DetectionStats()).add(boxes, scores, gt)
        allst = DetectionStats()
        for st in per_bin.values():
            allst = allst.merged(st)
        best = allst.best_f1()
        res = {
            "all": {
                **best,
                "AP50": allst.ap50(),
                "frames": allst.n_frames,
                "clips": len(clips),
                "at_0.3": allst.at(0.3),
            },
            "mean_detect_ms": 1000.0 * t_inf / max(n_inf, 1),
        }
        for b, st in sorted(per_bin.items()):
            res[b] = {**st.at(best["threshold"]), "AP50": st.ap50(), "frames": st.n_frames}
        results[modality] = res
    return results


def markdown(results: dict) -> str:
    """Per-modality, per-distance-bin table."""
    lines = [
        "| modality | subset | frames | GT boxes | P | R | F1 | AP50 | mean IoU of TPs |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for m, res in results.items():
        for k in ("all", "CLOSE", "MEDIUM", "DISTANT"):
            if k not in res:
                continue
            r = res[k]
            lines.append(
                f"| {m} | {k} | {r['frames']} | {r['n_gt']} | {r['P']:.3f} | {r['R']:.3f} | "
                f"{r['F1']:.3f} | {r['AP50']:.3f} | {r['mIoU']:.3f} |"
            )
    thr = ", ".join(f"{m} {res['all']['threshold']:.2f}" for m, res in results.items())
    lines.append(f"\nScore threshold (best F1 per modality, used for the bins too): {thr}.")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("--step", type=int, default=10, help="evaluate every Nth frame of each val clip")
    ap.add_argument("--max-clips", type=int, default=None)
    ap.add_argument("--json", help="write the results here")
    ap.add_argument("--scale-rgb", type=float, default=None, help="override input_scale_rgb")
    ap.add_argument("--scale-ir", type=float, default=None, help="override input_scale_ir")
    ap.add_argument("--box-scale-rgb", type=float, default=None)
    ap.add_argument("--box-scale-ir", type=float, default=None)
    ap.add_argument("--box-pad-rgb", type=float, default=None)
    ap.add_argument("--box-pad-ir", type=float, default=None)
    ap.add_argument("--only", choices=["ir", "rgb"], default=None, help="evaluate one modality")
    ap.add_argument("--flip-tta", action="store_true", help="average in the mirrored frame's maps")
    args = ap.parse_args(argv)
    over: dict = {"flip_tta_rgb": args.flip_tta, "flip_tta_ir": args.flip_tta}
    for name in ("scale_rgb", "scale_ir"):
        if getattr(args, name) is not None:
            over[f"input_{name}"] = getattr(args, name)
    for name in ("box_scale_rgb", "box_scale_ir", "box_pad_rgb", "box_pad_ir"):
        if getattr(args, name) is not None:
            over[name] = getattr(args, name)
    res = evaluate_model(
        args.model,
        args.step,
        max_clips=args.max_clips,
        cfg=DetectorConfig(**over),
        modalities=(args.only,) if args.only else ("ir", "rgb"),
    )
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1))
    print(markdown(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
