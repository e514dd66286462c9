"""Evaluate the shipped classifier through the runtime path on the real validation clips.

Per crop (every ``step``-th frame, ONNX encoder + prototypes, unknowns count as misses) and per
track (ground-truth boxes as confirmed tracks fed to :class:`TrackClassifier`; the label a track
ends with, and whether it locked).

    python -m training.classifier_eval --modality ir --out work/classifier/eval_ir.json
    python -m training.classifier_eval --modality ir --no-flip-tta \
        --encoder models/classifier/ir_encoder_undistilled.onnx \
        --prototypes models/classifier/prototypes_ir_undistilled.npz
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from evaluation.real_footage import iter_frames, link_tracks, read_labels, read_manifest, split_clips
from perception.classification.config import ClassifierConfig
from perception.classification.crops import square_crop
from perception.classification.voting import build_track_classifier
from perception.types import CLASS_NAMES, CameraIntrinsics, Frame, Track, TrackState
from training.classifier_metrics import per_class_f1


def evaluate(modality: str, cfg: ClassifierConfig, crop_step: int = 5, max_clips: int | None = None) -> dict:
    _, val = split_clips(read_manifest())
    clips = [c for c in val if c.modality == modality][:max_clips]
    crop_true, crop_pred = [], []
    track_true, track_pred, locked = [], [], []
    for clip in clips:
        labels = read_labels(clip)
        objs = link_tracks(labels)
        by_frame: dict[int, list] = defaultdict(list)
        for o in objs:
            by_frame[o.frame].append(o)
        tc = build_track_classifier(cfg, modality)  # type: ignore[arg-type]  # fresh votes per clip
        final: dict[int, tuple[str, str, bool]] = {}
        intr = CameraIntrinsics.from_hfov(clip.width, clip.height, 0.5)
        for idx, img in iter_frames(clip):
            gts = [g for g in by_frame.get(idx, []) if g.class_name in CLASS_NAMES]
            if idx % crop_step == 0 and gts:
                crops = [
                    square_crop(img, g.box, tc.encoder.input_size, cfg.padding, cfg.min_crop_px) for g in gts
                ]
                pred = tc.classifier.predict_indices(tc.encoder.embed(crops))
                crop_true += [CLASS_NAMES.index(g.class_name) for g in gts]
                crop_pred += list(pred)
            tracks = [Track(g.track_id, np.array(g.box, float), 1.0, TrackState.CONFIRMED) for g in gts]
            frame = Frame(img, idx / clip.fps, idx, modality, intr)  # type: ignore[arg-type]
            for t, g in zip(tc.update(frame, tracks), gts, strict=True):
                final[t.track_id] = (g.class_name, t.label, t.class_locked)
        # Tracks seen fewer than 3 frames are linker fragments, not tracks a pipeline would confirm.
        counts = defaultdict(int)
        for o in objs:
            counts[o.track_id] += 1
        for tid, (gt, lab, lk) in final.items():
            if counts[tid] >= 3:
                track_true.append(CLASS_NAMES.index(gt))
                track_pred.append(CLASS_NAMES.index(lab) if lab in CLASS_NAMES else -1)
                locked.append(lk)
    return {
        "modality": modality,
        "clips": len(clips),
        "per_crop": per_class_f1(np.array(crop_true), np.array(crop_pred)),
        "per_track": per_class_f1(np.array(track_true), np.array(track_pred)),
        "tracks": len(track_true),
        "locked_fraction": float(np.mean(locked)) if locked else 0.0,
        "locked_accuracy": float(np.mean(np.array(track_true)[locked] == np.array(track_pred)[locked]))
        if any(locked)
        else 0.0,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--modality", choices=["rgb", "ir"], required=True)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--max-clips", type=int)
    ap.add_argument("--no-flip-tta", action="store_true", help="embed crops without their mirror image")
    ap.add_argument("--encoder", help="encoder ONNX for --modality (default: the shipped one)")
    ap.add_argument("--prototypes", help="prototype file for --modality (default: the shipped one)")
    args = ap.parse_args()
    over: dict = {}
    if args.no_flip_tta:
        over |= {"flip_tta_rgb": False, "flip_tta_ir": False}
    if args.encoder:
        over[f"{args.modality}_encoder"] = args.encoder
    if args.prototypes:
        over[f"{args.modality}_prototypes"] = args.prototypes
    res = evaluate(args.modality, ClassifierConfig(**over), max_clips=args.max_clips)
    text = json.dumps(res, indent=2)
    if args.out:
        args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
