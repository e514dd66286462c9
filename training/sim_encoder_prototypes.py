"""Simulated-camera prototypes from the runtime's own crops (the detector's boxes, not the truth's).

The sim encoder's prototypes were cut around ground-truth boxes. At run time the crop is centred on
the tracker's box, which is the detector's: in thermal it boxes the warm part of a target (a
helicopter's engine and a faint body, a box a third smaller than the truth's), so the runtime crop
shows the target larger in its window and differently framed than any prototype's crops. This adds,
per camera, prototypes clustered from runtime crops of training seeds (``bench.class_replay record``
on seeds 100-999, never a tuning or held-out seed): every recorded crop of a confirmed, observed
track whose box pairs with a ground-truth target at IoU 0.5 takes that target's class. The rows
are appended to the file's ground-truth-crop rows (``prototype_source`` "sim_runtime"); the open-set
threshold stays, the softmax temperature is refitted on the runtime crops of calibration recordings.

    python -m training.sim_encoder_prototypes --train work/clsrec/train/s1*.pkl \
        --calibration work/clsrec/train/s130.pkl --out-dir work/classifier/runtime_protos
"""

from __future__ import annotations

import argparse
import json
import logging
import pickle
from pathlib import Path

import numpy as np

from perception.classification.encoder import OnnxEncoder
from perception.classification.prototypes import PrototypeClassifier
from perception.types import CLASS_NAMES
from training.sim_prototypes import calibrate_temperature, class_prototypes

log = logging.getLogger(__name__)
SOURCE_RUNTIME = "sim_runtime"
CAMERAS = {"rgb": "rgb", "ir": "thermal"}  # prototype file's camera -> recording's modality


def runtime_crops(
    paths: list[Path], modality: str, step: int = 1
) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """Crops of ``modality`` ("rgb" | "thermal") in ``class_replay`` recordings whose box pairs with a
    target, their class index and box size (longer side, px); every ``step``-th crop of a track."""
    from bench.class_errors import crop_table

    crops, y, size = [], [], []
    for path in paths:
        with open(path, "rb") as f:
            data = pickle.load(f)
        if data["seed"] < 100 or data["seed"] > 999:
            raise SystemExit(f"{path}: seed {data['seed']}: training crops come from seeds 100-999 only")
        recs = data["modalities"].get(modality, [])
        byname = {r.name: r for r in recs}
        count: dict[tuple[str, int], int] = {}
        for row in crop_table(recs):
            if row["true"] is None:
                continue
            k = (row["scenario"], row["track_id"])
            count[k] = count.get(k, 0) + 1
            if (count[k] - 1) % step:
                continue
            crops.append(byname[row["scenario"]].crops[row["key"]])
            y.append(CLASS_NAMES.index(row["true"]))
            size.append(row["size_px"])
    return crops, np.asarray(y, np.int64), np.asarray(size, np.float32)


def embed_all(encoder: OnnxEncoder, crops: list[np.ndarray], batch: int = 128) -> np.ndarray:
    """Embeddings of ``crops`` in batches (the runtime's encoder, its mirrored-crop TTA)."""
    if not crops:
        return np.zeros((0, encoder.dim), np.float32)
    return np.concatenate([encoder.embed(crops[i : i + batch]) for i in range(0, len(crops), batch)])


def capped(y: np.ndarray, per_class: int, seed: int = 0) -> np.ndarray:
    """Indices of at most ``per_class`` crops of each class (seeded; drones outnumber the rest)."""
    rng = np.random.default_rng(seed)
    idx = [rng.permutation(np.flatnonzero(y == c))[:per_class] for c in np.unique(y)]
    return np.sort(np.concatenate(idx)) if idx else np.zeros(0, np.int64)


def with_runtime_rows(
    base: PrototypeClassifier,
    emb: np.ndarray,
    y: np.ndarray,
    k: int,
    crops_per_prototype: int,
    seed: int = 0,
    replace: bool = False,
    min_class_crops: int = 1,
) -> PrototypeClassifier:
    """``base``'s rows (unless ``replace``) plus up to ``k`` runtime-crop prototypes per class; a class
    with fewer than ``min_class_crops`` runtime crops gets none (a prototype of a handful of crops of
    one target is that target, not its class)."""
    ok = np.isin(y, [c for c in np.unique(y) if np.sum(y == c) >= min_class_crops])
    if replace and not np.all(np.isin(np.arange(len(base.class_names)), y[ok])):
        raise ValueError("replace needs runtime crops of every class")
    if not ok.any() or k == 0:  # no class has enough runtime crops: the base rows alone
        return PrototypeClassifier(
            base.prototypes, base.class_names, base.unknown_threshold, base.temperature, base.prototype_class
        )
    protos, owner = class_prototypes(emb[ok], y[ok], k, seed, crops_per_prototype)
    if not replace:
        protos = np.concatenate([base.prototypes, protos])
        owner = np.concatenate([base.prototype_class, owner])
    return PrototypeClassifier(protos, base.class_names, base.unknown_threshold, base.temperature, owner)


def build(
    encoder_path: str,
    base_path: str,
    camera: str,
    train: list[Path],
    calibration: list[Path],
    k: int = 8,
    crops_per_prototype: int = 50,
    per_class: int = 1500,
    step: int = 1,
    replace: bool = False,
    min_class_crops: int = 1,
) -> tuple[PrototypeClassifier, dict]:
    """The prototype file of ``camera`` ("rgb" | "ir") with runtime-crop rows, and what it was made of."""
    enc = OnnxEncoder(encoder_path, flip_tta=True)
    base = PrototypeClassifier.load(base_path, expected_dim=enc.dim)
    mod = CAMERAS[camera]
    if k == 0:  # a calibration only: no rows, no training crops to embed
        crops, y = [], np.zeros(0, np.int64)
    else:
        crops, y, _ = runtime_crops(train, mod, step)
    keep = capped(y, per_class)
    emb = embed_all(enc, [crops[i] for i in keep]) if len(keep) else np.zeros((0, enc.dim), np.float32)
    y = y[keep]
    clf = with_runtime_rows(
        base, emb, y, k, crops_per_prototype, replace=replace, min_class_crops=min_class_crops
    )
    info: dict = {"train_crops": np.bincount(y, minlength=len(CLASS_NAMES)).tolist()}
    if calibration:
        ccrops, cy, _ = runtime_crops(calibration, mod)
        if len(cy):
            clf.temperature = calibrate_temperature(clf, embed_all(enc, ccrops), cy)
            info["calibration_crops"] = np.bincount(cy, minlength=len(CLASS_NAMES)).tolist()
    info["temperature"] = clf.temperature
    info["unknown_threshold"] = clf.unknown_threshold
    info["prototypes_per_class"] = np.bincount(clf.prototype_class, minlength=len(CLASS_NAMES)).tolist()
    return clf, info


def save(clf: PrototypeClassifier, base_path: str, out: Path, info: dict) -> None:
    """Write ``out`` (.npz, atomically) and its .json, keeping the base file's crop size and sources."""
    with np.load(base_path, allow_pickle=False) as z:
        src = [str(s) for s in z["prototype_source"]] if "prototype_source" in z else []
        crop_size = int(z["crop_size"]) if "crop_size" in z else 96
    n_base = len(src)
    source = (src + [SOURCE_RUNTIME] * (len(clf.prototypes) - n_base))[-len(clf.prototypes) :]
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.stem + ".tmp.npz")
    clf.save(tmp, crop_size=crop_size, prototype_source=np.array(source))
    tmp.replace(out)
    # The base file's account of how it was made stays; what this step changed is added to it.
    base_json = Path(base_path).with_suffix(".json")
    side = (
        json.loads(base_json.read_text()) if base_json.is_file() else {"class_names": list(clf.class_names)}
    )
    side.update(
        temperature=clf.temperature,
        unknown_threshold=clf.unknown_threshold,
        prototypes_per_class=info.get("prototypes_per_class", side.get("prototypes_per_class")),
        runtime_crops=info,
    )
    out.with_suffix(".json").write_text(json.dumps(side, indent=2) + "\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--encoder", default="models/classifier/sim_encoder.onnx")
    ap.add_argument("--rgb-base", default="models/classifier/prototypes_rgb_sim.npz")
    ap.add_argument("--ir-base", default="models/classifier/prototypes_ir_sim.npz")
    ap.add_argument("--train", nargs="*", default=[], help="class_replay recordings of seeds 100-999")
    ap.add_argument("--calibration", nargs="*", default=[], help="recordings that refit the temperature")
    ap.add_argument("--k", type=int, default=8, help="most runtime prototypes per class")
    ap.add_argument("--crops-per-prototype", type=int, default=50)
    ap.add_argument("--per-class", type=int, default=1500, help="most runtime crops per class")
    ap.add_argument("--step", type=int, default=1, help="every n-th crop of a track")
    ap.add_argument("--replace", action="store_true", help="runtime rows only (drop the base rows)")
    ap.add_argument(
        "--min-class-crops", type=int, default=1, help="fewer runtime crops: no rows for the class"
    )
    ap.add_argument("--out-dir", required=True)
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    out = Path(args.out_dir)
    for cam, base in (("rgb", args.rgb_base), ("ir", args.ir_base)):
        clf, info = build(
            args.encoder,
            base,
            cam,
            [Path(p) for p in args.train],
            [Path(p) for p in args.calibration],
            args.k,
            args.crops_per_prototype,
            args.per_class,
            args.step,
            args.replace,
            args.min_class_crops,
        )
        if args.k:
            info.update(train=[str(p) for p in args.train], replace=args.replace)
        else:  # a calibration only: no rows were added
            info.pop("train_crops", None)
        info.update(calibration=list(args.calibration))
        save(clf, base, out / Path(base).name, info)
        log.info("%s: %s", cam, json.dumps(info))


if __name__ == "__main__":
    main()
