"""Pick the runtime box-size multiplier per modality on TRAIN clips (never validation clips).

The model's boxes come out slightly smaller than the dataset's labels (IoU-trained boxes shrink under
localisation uncertainty, and the labels carry a margin); the multiplier that maximises F1 at IoU 0.5 on
a subset of train clips becomes ``DetectorConfig.box_scale_rgb/ir``.

Usage: ``python -m perception.training.detector_calibrate models/detector/eyeinsky_det.onnx``
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from perception.datasets.real_footage import iter_frames, read_labels, read_manifest, split_clips
from perception.detection.config import DetectorConfig
from perception.detection.decode import scale_boxes
from perception.detection.onnx_detector import build_detector
from perception.training.detector_eval import DetectionStats
from perception.types import CameraIntrinsics, Frame

SCALES = (1.0, 1.05, 1.1, 1.15, 1.2, 1.25, 1.3)


def calibrate(model_path: str | Path, clip_stride: int = 3, frame_step: int = 40) -> dict:
    """Best F1 per candidate multiplier and modality on every ``clip_stride``-th train clip."""
    train, _ = split_clips(read_manifest())
    out: dict = {}
    for modality, sensor in (("ir", "IR"), ("rgb", "RGB")):
        cfg = DetectorConfig(model=str(Path(model_path).resolve()), box_scale_rgb=1.0, box_scale_ir=1.0,
                             score_threshold=0.05, providers=["CPUExecutionProvider"])
        det = build_detector(cfg, modality)
        stats = {k: DetectionStats() for k in SCALES}
        for clip in [c for c in train if c.sensor == sensor][::clip_stride]:
            labels = read_labels(clip)
            for fi, img in iter_frames(clip, frame_step):
                frame = Frame(image=img, timestamp=0.0, seq=fi, modality=modality,
                              intrinsics=CameraIntrinsics.from_hfov(img.shape[1], img.shape[0], 0.6))
                dets = det.detect(frame)
                boxes = np.asarray([d.box for d in dets], np.float32).reshape(-1, 4)
                scores = np.asarray([d.score for d in dets], np.float32)
                gt = np.asarray([b for _, b in labels.get(fi, [])], np.float32).reshape(-1, 4)
                for k, st in stats.items():
                    st.add(scale_boxes(boxes, k), scores, gt)
        f1 = {k: st.best_f1()["F1"] for k, st in stats.items()}
        out[modality] = {"f1_by_scale": f1, "best": max(f1, key=f1.get)}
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
