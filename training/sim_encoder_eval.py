"""Per-crop accuracy of a simulated-camera encoder by class and box size, per camera.

Crops are cut around the ground-truth boxes of suite seeds rendered for this (``training.sim_crops``,
the runtime's crop function) and classified as the runtime does (ONNX encoder, mirrored-crop TTA,
the prototype file's open-set threshold). Prints, per camera, each class's recall in box-size bins
(the box's longer side, px) and the macro-F1 over all crops.

    python -m training.sim_encoder_eval --seeds 5 6 7
    python -m training.sim_encoder_eval --encoder work/x/enc.onnx --rgb-prototypes ... --ir-prototypes ...
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

import numpy as np

from perception.types import CLASS_NAMES

SIZE_BINS: tuple[tuple[float, float], ...] = ((0, 8), (8, 16), (16, 32), (32, 64), (64, 1e9))


def _bin_name(lo: float, hi: float) -> str:
    return f"{lo:g}-{hi:g}" if hi < 1e9 else f">={lo:g}"


def size_bin_table(y: np.ndarray, pred: np.ndarray, size_px: np.ndarray) -> dict:
    """Recall per class and size bin ({class: {bin: [right, n]}}) and per-crop macro-F1 / accuracy."""
    from training.classifier_metrics import per_class_f1

    table: dict[str, dict[str, list[int]]] = {}
    for c, name in enumerate(CLASS_NAMES):
        row = {}
        for lo, hi in SIZE_BINS:
            m = (y == c) & (size_px >= lo) & (size_px < hi)
            row[_bin_name(lo, hi)] = [int(np.sum(pred[m] == c)), int(m.sum())]
        table[name] = row
    f1 = per_class_f1(y, pred)
    return {"bins": table, "macro_f1": f1["macro_f1"], "accuracy": f1["accuracy"]}


def subsample(crops: dict, per_class: int, seed: int = 0) -> dict:
    """At most ``per_class`` crops of each class, drawn with ``seed`` (the drones outnumber the rest)."""
    rng = np.random.default_rng(seed)
    y = crops["y"]
    idx = [rng.permutation(np.flatnonzero(y == c))[:per_class] for c in np.unique(y)]
    keep = np.sort(np.concatenate(idx))
    return {k: v[keep] for k, v in crops.items()}


def evaluate(encoder: str, prototypes: dict[str, str], crops: dict, flip_tta: bool = True) -> dict:
    """Per camera ("rgb", "ir"), the size-bin table of ``crops`` (a ``load_parts`` dict)."""
    from perception.classification.encoder import OnnxEncoder
    from perception.classification.prototypes import PrototypeClassifier

    enc = OnnxEncoder(encoder, flip_tta=flip_tta)
    out = {}
    for m, path in prototypes.items():
        clf = PrototypeClassifier.load(path, expected_dim=enc.dim)
        images = crops["rgb"] if m == "rgb" else np.repeat(crops["thermal"][..., None], 3, axis=-1)
        emb = np.concatenate([enc.embed(list(images[i : i + 256])) for i in range(0, len(images), 256)])
        out[m] = size_bin_table(crops["y"], clf.predict_indices(emb), crops["size_px"])
    return out


def format_table(result: dict) -> str:
    """The size-bin tables as text: one row per class, 'right/n (recall)' per bin."""
    lines = []
    for m, r in result.items():
        bins = [_bin_name(lo, hi) for lo, hi in SIZE_BINS]
        lines.append(f"{m}: per-crop macro-F1 {r['macro_f1']:.3f}, accuracy {r['accuracy']:.3f}")
        lines.append("  " + f"{'class':<11}" + "".join(f"{b + ' px':>16}" for b in bins))
        for name, row in r["bins"].items():
            cells = []
            for b in bins:
                k, n = row[b]
                cells.append(f"{k}/{n} ({k / n:.2f})" if n else "-")
            lines.append("  " + f"{name:<11}" + "".join(f"{c:>16}" for c in cells))
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--encoder", default="models/classifier/sim_encoder.onnx")
    ap.add_argument("--rgb-prototypes", default="models/classifier/prototypes_rgb_sim.npz")
    ap.add_argument("--ir-prototypes", default="models/classifier/prototypes_ir_sim.npz")
    ap.add_argument("--seeds", type=int, nargs="+", default=[5, 6, 7], help="suite seeds (tuning seeds)")
    ap.add_argument("--step", type=int, default=6, help="every n-th frame")
    ap.add_argument("--duration", type=float, default=8.0, help="seconds of each suite scenario")
    ap.add_argument("--cache", default="work/classifier/sim/eval", help="folder of the crop parts")
    ap.add_argument(
        "--max-per-class", type=int, default=0, help="at most this many crops per class (seeded; 0: all)"
    )
    ap.add_argument("--json", help="also write the tables here")
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if any(s >= 1006 for s in args.seeds):
        raise SystemExit("seeds >= 1006 are held out for the final report; not rendered here")
    from training.sim_crops import CropParams, build_parts, load_parts, mixed_class_scenarios

    parts = build_parts(
        Path(args.cache),
        args.seeds,
        args.step,
        args.duration,
        mixed_class_scenarios(),
        args.step,
        0,
        0,
        CropParams(),
    )
    crops = load_parts(parts)
    if args.max_per_class:
        crops = subsample(crops, args.max_per_class)
    result = evaluate(args.encoder, {"rgb": args.rgb_prototypes, "ir": args.ir_prototypes}, crops)
    print(format_table(result))
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
