"""Class prototypes from simulator renders, added beside the real-footage ones in the prototype files.

The encoders were trained on real footage only, and the simulator's targets land far from the real
prototypes of their class (a rendered quadcopter read as an airplane). The classifier is nearest
prototype, so the cheapest fix that leaves real footage alone is to give each class a few more
prototypes where its rendered crops lie, in a file of their own that the simulator profile loads
(``configs/profiles/sim.yaml``; beside the real rows they took real crops from their classes, so real
cameras keep the real prototypes alone): crops of the suite's scenarios rendered with tuning seeds
(never the held-out ones), optionally with random simulator samples
(``sim_fixtures.samples.random_training_sample``), embedded by the shipped encoder as the runtime
does (mirrored-crop TTA as configured), clustered per class (k-means on the unit sphere). The real
rows stay as they are, and the open-set threshold; the softmax temperature is chosen anew (least NLL)
on crops of another tuning seed, since rendered crops sit closer to their prototypes than real ones.

    python -m training.sim_prototypes --suite-seeds 1,2 --suite-step 8 --crops-per-prototype 32

The crops are cached (``--crops``, git-ignored ``work/``); ``prototypes_rgb.npz`` gives
``prototypes_rgb_sim.npz`` (and a ``.json`` saying how it was made) in ``--out-dir``, the same for IR.
The simulator profile no longer loads these: it has an encoder of its own
(``training.sim_encoder_train``, which reuses the clustering and calibration here), so the command
writes into ``work/`` and leaves the shipped files alone.
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

import numpy as np
from scipy.cluster.vq import kmeans2

from perception.classification.config import ClassifierConfig
from perception.classification.encoder import OnnxEncoder, l2_normalize
from perception.classification.prototypes import PrototypeClassifier
from perception.types import CLASS_NAMES
from training.prototype_calibration import fit_temperature

log = logging.getLogger(__name__)

REPO = Path(__file__).resolve().parents[1]
SOURCE_REAL, SOURCE_SIM = "real", "sim"


def class_prototypes(
    emb: np.ndarray, labels: np.ndarray, k: int, seed: int = 0, crops_per_prototype: int = 2
) -> tuple[np.ndarray, np.ndarray]:
    """Up to ``k`` unit-norm prototypes per class (k-means++ on L2-normalised embeddings).

    A class gets one prototype per ``crops_per_prototype`` of its crops (at least one, its mean; at
    most ``k``), so prototypes are as dense as the crops: like a nearest-neighbour rule, the nearest
    prototype then keeps the classes' frequencies instead of favouring a rare class cut as finely as a
    common one. Returns ``(prototypes (M x D), owning class (M,))``.
    """
    emb = l2_normalize(emb)
    protos, owner = [], []
    for c in np.unique(labels):
        sel = emb[labels == c]
        kc = int(min(k, max(1, round(len(sel) / crops_per_prototype))))
        if kc > 1:
            centres, assign = kmeans2(sel.astype(np.float64), kc, minit="++", seed=seed + int(c))
            centres = [sel[assign == j].mean(axis=0) for j in range(kc) if np.any(assign == j)]
        else:
            centres = [sel.mean(axis=0)]
        protos += centres
        owner += [int(c)] * len(centres)
    return l2_normalize(np.asarray(protos, np.float32)), np.asarray(owner, np.int64)


def real_rows(path: Path) -> tuple[PrototypeClassifier, np.ndarray, np.ndarray, dict]:
    """The real-footage prototypes of a prototype file (every row of a file made before sim rows)."""
    clf = PrototypeClassifier.load(path)
    with np.load(path, allow_pickle=False) as z:
        source = np.array(z["prototype_source"]) if "prototype_source" in z else None
        meta = {k: np.array(z[k]) for k in z.files if k == "crop_size"}
    keep = np.ones(len(clf.prototypes), bool) if source is None else source == SOURCE_REAL
    return clf, clf.prototypes[keep], clf.prototype_class[keep], meta


TEMPERATURES = (0.01, 0.015, 0.02, 0.03, 0.04, 0.05, 0.07, 0.1, 0.15, 0.2, 0.3)


def calibrate_temperature(clf: PrototypeClassifier, emb: np.ndarray, labels: np.ndarray) -> float:
    """The softmax temperature of :data:`TEMPERATURES` with the least NLL of ``labels`` (as the real
    files' temperature was chosen on their validation crops)."""
    return fit_temperature(clf.similarities(emb), labels, TEMPERATURES, default=clf.temperature)


def sim_path(path: Path) -> Path:
    """``prototypes_rgb_sim.npz`` beside ``prototypes_rgb.npz``: the simulated camera's file."""
    return path.with_name(path.stem + "_sim.npz")


def add_sim_prototypes(
    path: Path,
    emb: np.ndarray,
    labels: np.ndarray,
    k: int,
    seed: int = 0,
    out: Path | None = None,
    crops_per_prototype: int = 2,
    calibration: tuple[np.ndarray, np.ndarray] | None = None,
) -> dict:
    """Write ``out`` (default ``path`` itself) as the real prototypes of ``path`` plus ``k`` per class
    from simulator embeddings."""
    out_path = path if out is None else out
    clf, real, real_cls, meta = real_rows(path)
    sim, sim_cls = class_prototypes(emb, labels, k, seed, crops_per_prototype)
    out = PrototypeClassifier(
        np.concatenate([real, sim]),
        clf.class_names,
        clf.unknown_threshold,
        clf.temperature,
        np.concatenate([real_cls, sim_cls]),
    )
    if calibration is not None:  # the simulator's crops sit closer to their prototypes than real ones
        out.temperature = calibrate_temperature(out, *calibration)
    source = np.array([SOURCE_REAL] * len(real) + [SOURCE_SIM] * len(sim))
    tmp = out_path.with_name(out_path.stem + ".tmp.npz")
    out.save(tmp, prototype_source=source, **meta)
    tmp.replace(out_path)
    counts = {CLASS_NAMES[c]: int(np.sum(labels == c)) for c in np.unique(labels)}
    return {
        "real_prototypes": len(real),
        "sim_prototypes": len(sim),
        "sim_crops_per_class": counts,
        "temperature": out.temperature,
    }


def suite_crops(
    seeds: list[int], step: int, duration_s: float = 8.0, size: int = 96, padding: float = 1.5
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(rgb crops, thermal crops (grey), labels)`` of every labelled target of 3 px or more in every
    ``step``-th frame of the first ``duration_s`` of each suite scenario, rendered with ``seeds``."""
    from perception.classification.crops import square_crop
    from sim_fixtures.scenario import SUITE_DEFAULT, get_scenario

    rgb, thermal, labels = [], [], []
    for seed in seeds:
        for name in SUITE_DEFAULT:
            sc = get_scenario(name, seed=seed, width=360, height=360, hfov=0.6, duration_s=duration_s)
            for i in range(0, sc.num_frames, step):
                f = sc.render_frame(i, ("rgb", "thermal"))
                th = f.images["thermal"]
                th = th if th.ndim == 3 else np.repeat(th[..., None], 3, axis=2)
                for g in f.gt:
                    x1, y1, x2, y2 = g.box
                    if g.class_name not in CLASS_NAMES or max(x2 - x1, y2 - y1) < 3.0:
                        continue
                    rgb.append(square_crop(f.images["rgb"], g.box, size, padding, 32.0))
                    thermal.append(square_crop(th, g.box, size, padding, 32.0)[..., 0])
                    labels.append(CLASS_NAMES.index(g.class_name))
            log.info("suite crops: seed %d %s, %d so far", seed, name, len(labels))
    return np.stack(rgb), np.stack(thermal), np.asarray(labels, np.int64)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--suite-seeds",
        default="1,2",
        help="render the suite's scenarios with these seeds (tuning seeds, never the held-out ones)",
    )
    ap.add_argument("--suite-step", type=int, default=8, help="every n-th frame of the first 8 s")
    ap.add_argument("--samples", type=int, default=0, help="also this many random simulator samples")
    ap.add_argument("--seed", type=int, default=30, help="generator seed of the random samples")
    ap.add_argument("--k", type=int, default=96, help="most simulator prototypes per class")
    ap.add_argument("--crops-per-prototype", type=int, default=32, help="one prototype per this many crops")
    ap.add_argument("--crops", type=Path, default=REPO / "work" / "sim_proto_crops.npz", help="crop cache")
    ap.add_argument("--modality", choices=("rgb", "ir", "both"), default="both")
    ap.add_argument(
        "--calibration-seeds", default="0", help="suite seeds whose crops choose the softmax temperature"
    )
    ap.add_argument("--calibration-step", type=int, default=12, help="every n-th frame for calibration")
    ap.add_argument("--calibration-crops", type=Path, default=REPO / "work" / "sim_calib_crops.npz")
    ap.add_argument("--out-dir", type=Path, default=REPO / "work" / "sim_prototypes", help="output folder")
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    from training.classifier_data import build_sim_cache

    seeds = [int(v) for v in args.suite_seeds.split(",") if v.strip()]
    if not args.crops.is_file():
        rgb, thermal, labels = suite_crops(seeds, args.suite_step)
        if args.samples:
            tmp = args.crops.with_name(args.crops.stem + ".samples.npz")
            build_sim_cache(tmp, args.samples, min_box_px=3.0, seed=args.seed, width=360, height=360)
            r = np.load(tmp)
            rgb, thermal = np.concatenate([rgb, r["rgb"]]), np.concatenate([thermal, r["thermal"]])
            labels = np.concatenate([labels, r["y"]])
        args.crops.parent.mkdir(parents=True, exist_ok=True)
        np.savez(args.crops, rgb=rgb, thermal=thermal, y=labels)
    cal_seeds = [int(v) for v in args.calibration_seeds.split(",") if v.strip()]
    if cal_seeds and not args.calibration_crops.is_file():
        rgb, thermal, labels = suite_crops(cal_seeds, args.calibration_step)
        np.savez(args.calibration_crops, rgb=rgb, thermal=thermal, y=labels)
    cal = np.load(args.calibration_crops) if cal_seeds else None
    z = np.load(args.crops)
    labels = z["y"]
    cfg = ClassifierConfig()
    for modality in ("rgb", "ir") if args.modality == "both" else (args.modality,):
        if modality == "rgb":
            crops = list(z["rgb"])
            cal_crops = list(cal["rgb"]) if cal is not None else []
            enc_path, proto_path, tta = cfg.rgb_encoder, cfg.rgb_prototypes, cfg.flip_tta_rgb
        else:
            crops = [np.repeat(c[..., None], 3, axis=2) for c in z["thermal"]]
            cal_crops = (
                [np.repeat(c[..., None], 3, axis=2) for c in cal["thermal"]] if cal is not None else []
            )
            enc_path, proto_path, tta = cfg.ir_encoder, cfg.ir_prototypes, cfg.flip_tta_ir
        enc = OnnxEncoder(REPO / enc_path, flip_tta=tta)

        def embed(cs: list[np.ndarray], enc: OnnxEncoder = enc) -> np.ndarray:
            return np.concatenate([enc.embed(cs[i : i + 64]) for i in range(0, len(cs), 64)])

        emb = embed(crops)
        calibration = (embed(cal_crops), cal["y"]) if cal is not None else None
        base = REPO / proto_path
        args.out_dir.mkdir(parents=True, exist_ok=True)
        out = args.out_dir / sim_path(base).name
        report = add_sim_prototypes(
            base,
            emb,
            labels,
            args.k,
            out=out,
            crops_per_prototype=args.crops_per_prototype,
            calibration=calibration,
        )
        report |= {
            "from": base.name,
            "samples": args.samples,
            "seed": args.seed,
            "k": args.k,
            "crops_per_prototype": args.crops_per_prototype,
            "calibration_seeds": cal_seeds,
            "flip_tta": tta,
        }
        out.with_suffix(".json").write_text(json.dumps({"sim_prototypes": report}, indent=2) + "\n")
        log.info("%s: %s", out, report)


if __name__ == "__main__":
    main()
