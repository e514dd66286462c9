"""Pick the runtime box-size multiplier and margin per modality on TRAIN clips (never validation clips).

The dataset's labels carry a margin of a pixel or two around the visible object, which the model's
boxes under-predict on small objects (IoU-trained boxes shrink under localisation uncertainty). Box
``b -> scale * b + 2 * pad`` (about its centre): the (scale, pad) that maximises F1 at IoU 0.5 on the
train clips becomes ``DetectorConfig.box_scale_rgb/ir`` and ``box_pad_rgb/ir``. A pure multiplier
(the earlier calibration) cannot fit a constant margin: it over-grows large boxes to fit small ones.

Usage: ``python -m training.detector_calibrate models/detector/eyeinsky_det.onnx``
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from evaluation.real_footage import iter_frames, read_labels, read_manifest, split_clips
from perception.detection.config import DetectorConfig
from perception.detection.decode import scale_boxes
from perception.detection.onnx_detector import build_detector
from perception.types import CameraIntrinsics, Frame
from training.detector_eval import DetectionStats

SCALES = (0.8, 0.85, 0.9, 0.95, 1.0, 1.05, 1.1, 1.15, 1.2, 1.25)
PADS = (0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0)


def calibrate(model_path: str | Path, clip_stride: int = 1, frame_step: int = 20) -> dict:
    """Best F1 per candidate (scale, pad) and modality on every ``clip_stride``-th train clip.

    Returns ``{modality: {"f1": {"scale,pad": F1}, "best": {"scale": s, "pad": p, "F1": f}}}``.
    """
    train, _ = split_clips(read_manifest())
    out: dict = {}
    for modality, sensor in (("ir", "IR"), ("rgb", "RGB")):
        cfg = DetectorConfig(
            model=str(Path(model_path).resolve()),
            box_scale_rgb=1.0,
            box_scale_ir=1.0,
            box_pad_rgb=0.0,
            box_pad_ir=0.0,
            score_threshold=0.05,
            providers=["CPUExecutionProvider"],
        )
        det = build_detector(cfg, modality)
        stats = {(k, p): DetectionStats() for k in SCALES for p in PADS}
        for clip in [c for c in train if c.sensor == sensor][::clip_stride]:
            labels = read_labels(clip)
            for fi, img in iter_frames(clip, frame_step):
                frame = Frame(
                    image=img,
                    timestamp=0.0,
                    seq=fi,
                    modality=modality,
                    intrinsics=CameraIntrinsics.from_hfov(img.shape[1], img.shape[0], 0.6),
                )
                dets = det.detect(frame)
                boxes = np.asarray([d.box for d in dets], np.float32).reshape(-1, 4)
                scores = np.asarray([d.score for d in dets], np.float32)
                gt = np.asarray([b for _, b in labels.get(fi, [])], np.float32).reshape(-1, 4)
                for (k, p), st in stats.items():
                    st.add(scale_boxes(boxes, k, p), scores, gt)
        f1 = {kp: st.best_f1()["F1"] for kp, st in stats.items()}
        k, p = max(f1, key=f1.get)
        out[modality] = {
            "f1": {f"{a},{b}": v for (a, b), v in f1.items()},
            "best": {"scale": k, "pad": p, "F1": f1[(k, p)]},
        }
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    res = calibrate(args.model)
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1))
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
