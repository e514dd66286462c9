"""Grouped-by-clip k-fold estimate of the crop classifier on real footage, with the encoders fixed.

The shipped figure (``training.classifier_eval``) tests on the validation clips whose crops also set
the open-set threshold and the softmax temperature, and which chose the encoder, its schedule and the
test-time setting. This command re-estimates it without that: clips are dealt into ``--folds`` folds
(stratified by the clip's class, a clip never split), and each fold is scored by prototypes and a
calibration made without it. Rows:

- ``shipped``: the shipped prototype file as is (prototypes from the training clips, calibration on
  all validation clips, the held-out fold included): the in-sample figure, per fold.
- ``train-protos, cal out-of-fold``: prototypes from the training clips' crops, threshold and
  temperature from the other validation folds: the shipped recipe with an honest calibration.
- ``fold-protos, cal out-of-fold``: prototypes and calibration from the other validation folds only.
- ``all clips``: folds over training and validation clips together, prototypes and calibration from
  the other folds; optimistic for held-out training clips (the encoder was trained on them), so their
  scores and the validation clips' are reported apart.

Per crop: every crop a track classifier would vote on (each ground-truth track's first frame and every
``every_n_frames``-th after), unknowns count as misses. Per track: those crops voted through the
runtime's rule (``perception.classification.voting``), ground-truth boxes as tracks, tracks of 3 or
more labelled frames. Spread: mean and standard deviation over folds, and a 90 % interval from
resampling clips (2000 draws) of the pooled out-of-fold predictions. The per-size and per-distance
breakdowns are of the ``fold-protos`` row, which needs the validation clips alone (``--val-only``
embeds nothing else).

    python -m training.classifier_kfold --modality ir --folds 5
"""

from __future__ import annotations

import argparse
import hashlib
import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from evaluation.real_footage import ClipInfo, read_manifest, split_clips
from perception.classification.config import ClassifierConfig
from perception.classification.prototypes import PrototypeClassifier, build_prototypes
from perception.classification.voting import _TrackVotes  # the runtime's voting rule, reused as is
from perception.types import CLASS_NAMES, UNKNOWN_LABEL
from training.classifier_embed_cache import ClipEmbeddings, clip_embeddings
from training.classifier_metrics import per_class_f1
from training.prototype_calibration import calibrate

log = logging.getLogger(__name__)
SIZE_BINS = (0, 8, 16, 32, 64, 1 << 20)  # longest labelled box side, px
MIN_TRACK_FRAMES = 3


def stratified_group_folds(clips: list[ClipInfo], k: int, seed: str = "kfold-v1") -> dict[str, int]:
    """Fold of each clip: clips of each class in a hashed order, dealt round-robin (a clip is one group)."""
    fold, start = {}, 0
    for cls in CLASS_NAMES:
        ranked = sorted(
            (c for c in clips if c.cls == cls),
            key=lambda c: hashlib.sha256(f"{seed}:{c.name}".encode()).hexdigest(),
        )
        for i, c in enumerate(ranked):
            fold[c.name] = (start + i) % k
        start += len(ranked)  # the next class starts where this one stopped, so fold sizes stay even
    return fold


def _stack(embs: list[ClipEmbeddings]) -> tuple[np.ndarray, np.ndarray]:
    return np.concatenate([e.emb for e in embs]), np.concatenate([e.y for e in embs])


def make_classifier(proto_src: list[ClipEmbeddings], cal_src: list[ClipEmbeddings]) -> PrototypeClassifier:
    """Class-mean prototypes of ``proto_src``, threshold and temperature calibrated on ``cal_src``."""
    pe, py = _stack(proto_src)
    protos = build_prototypes(pe, py, len(CLASS_NAMES))
    ce, cy = _stack(cal_src)
    thr, temp = calibrate(protos, ce, cy)
    return PrototypeClassifier(protos, list(CLASS_NAMES), thr, temp)


@dataclass
class Predictions:
    """Out-of-fold predictions: per crop and per track, with the clip and size of each crop."""

    crop_true: list[int]
    crop_pred: list[int]
    crop_clip: list[str]
    crop_size: list[float]
    track_true: list[int]
    track_pred: list[int]
    track_clip: list[str]

    @classmethod
    def empty(cls) -> Predictions:
        return cls([], [], [], [], [], [], [])


def predict_clip(
    e: ClipEmbeddings, clf: PrototypeClassifier, cfg: ClassifierConfig, out: Predictions
) -> None:
    """Append ``e``'s crop and track predictions to ``out`` (tracks vote in frame order)."""
    if not len(e):
        return
    results = clf.classify(e.emb)
    idx = {n: i for i, n in enumerate(CLASS_NAMES)}
    votes: dict[int, _TrackVotes] = {}
    true_of: dict[int, int] = {}
    for i in np.argsort(e.frame, kind="stable"):
        cs = results[i]
        out.crop_true.append(int(e.y[i]))
        out.crop_pred.append(idx.get(cs.label, -1))
        out.crop_clip.append(e.clip)
        out.crop_size.append(float(e.size_px[i]))
        tid = int(e.track[i])
        st = votes.setdefault(tid, _TrackVotes())
        if st.locked_label is None:  # a locked track is not classified again
            st.add(cs, cfg.min_confidence, cfg.lock_after_votes)
        true_of[tid] = int(e.y[i])
    for tid, st in votes.items():
        if e.track_frames.get(tid, 0) < MIN_TRACK_FRAMES:
            continue
        if st.locked_label is not None:
            label = st.locked_label
        else:
            scores = st.mean_scores()
            label = UNKNOWN_LABEL if 2 * st.unknown_votes > st.votes else max(scores, key=scores.__getitem__)
        out.track_true.append(true_of[tid])
        out.track_pred.append(idx.get(label, -1))
        out.track_clip.append(e.clip)


def _macro(y: list[int], p: list[int]) -> float:
    return per_class_f1(np.array(y), np.array(p))["macro_f1"]


def clip_bootstrap(
    true: list[int], pred: list[int], clip: list[str], draws: int = 2000
) -> tuple[float, float]:
    """5th and 95th percentile of macro-F1 over resamples of the clips (with replacement)."""
    rng = np.random.default_rng(0)
    names = sorted(set(clip))
    rows: dict[str, list[int]] = {n: [] for n in names}
    for i, c in enumerate(clip):
        rows[c].append(i)
    t, p = np.array(true), np.array(pred)
    vals = []
    for _ in range(draws):
        pick = rng.choice(len(names), len(names))
        sel = np.concatenate([rows[names[j]] for j in pick])
        vals.append(per_class_f1(t[sel], p[sel])["macro_f1"])
    return float(np.percentile(vals, 5)), float(np.percentile(vals, 95))


def summarise(per_fold: list[Predictions], pooled: Predictions) -> dict:
    """Per-fold macro-F1 (mean, sd), pooled per-class F1 and clip-bootstrap interval, crop and track."""
    out: dict = {}
    for level in ("crop", "track"):
        folds = [
            _macro(getattr(f, f"{level}_true"), getattr(f, f"{level}_pred"))
            for f in per_fold
            if getattr(f, f"{level}_true")
        ]
        t, p, c = (getattr(pooled, f"{level}_{k}") for k in ("true", "pred", "clip"))
        res = per_class_f1(np.array(t), np.array(p))
        lo, hi = clip_bootstrap(t, p, c)
        out[level] = {
            "fold_macro_f1": [round(v, 4) for v in folds],
            "mean": round(float(np.mean(folds)), 4),
            "sd": round(float(np.std(folds, ddof=1)), 4) if len(folds) > 1 else 0.0,
            "pooled_macro_f1": res["macro_f1"],
            "pooled_90": [round(lo, 4), round(hi, 4)],
            "per_class_f1": {k: v["f1"] for k, v in res["per_class"].items()},
            "per_class_n": {k: v["n"] for k, v in res["per_class"].items()},
            "per_class_fold_f1": {
                name: [
                    per_class_f1(
                        np.array(getattr(f, f"{level}_true")), np.array(getattr(f, f"{level}_pred"))
                    )["per_class"][name]["f1"]
                    for f in per_fold
                    if ci in getattr(f, f"{level}_true")
                ]
                for ci, name in enumerate(CLASS_NAMES)
            },
            "n": len(t),
        }
    return out


def size_breakdown(pred: Predictions) -> dict:
    """Per-crop recall of each class and the crop count, by the longest labelled box side."""
    t, p, s = np.array(pred.crop_true), np.array(pred.crop_pred), np.array(pred.crop_size)
    out = {}
    for lo, hi in zip(SIZE_BINS[:-1], SIZE_BINS[1:], strict=True):
        sel = (s >= lo) & (s < hi)
        name = f"{lo}-{hi} px" if hi < 1 << 20 else f">= {lo} px"
        row = {
            "n": int(sel.sum()),
            "accuracy": round(float(np.mean(t[sel] == p[sel])), 3) if sel.any() else None,
        }
        for ci, c in enumerate(CLASS_NAMES):
            m = sel & (t == ci)
            row[c] = [int(m.sum()), round(float(np.mean(p[m] == ci)), 3) if m.any() else None]
        out[name] = row
    return out


def confusion(pred: Predictions, level: str) -> list[list[int]]:
    """Rows: true class; columns: predicted class, then unknown."""
    n = len(CLASS_NAMES)
    m = np.zeros((n, n + 1), int)
    for a, b in zip(getattr(pred, f"{level}_true"), getattr(pred, f"{level}_pred"), strict=True):
        m[a, b if b >= 0 else n] += 1
    return m.tolist()


def run(
    modality: str,
    k: int,
    cache_dir: Path,
    cfg: ClassifierConfig,
    with_all: bool = True,
    with_train: bool = True,
) -> dict:
    """Every row of the module docstring for one modality (``with_train`` False: the rows that need
    no training-clip embeddings, ``shipped`` and ``fold-protos``)."""
    sensor = "IR" if modality == "ir" else "RGB"
    train, val = split_clips(read_manifest())
    train = [c for c in train if c.sensor == sensor]
    val = [c for c in val if c.sensor == sensor]
    with_all = with_all and with_train
    emb = clip_embeddings(val + (train if with_train else []), modality, cfg, cache_dir)
    info = {c.name: c for c in train + val}
    shipped = PrototypeClassifier.load(Path(cfg.ir_prototypes if modality == "ir" else cfg.rgb_prototypes))
    train_e = [emb[c.name] for c in train] if with_train else []
    rows: dict[str, dict] = {}

    def evaluate(name: str, clips: list[ClipInfo], make) -> Predictions:
        folds = stratified_group_folds(clips, k)
        per_fold, pooled = [], Predictions.empty()
        for f in range(k):
            test = [c for c in clips if folds[c.name] == f]
            rest = [c for c in clips if folds[c.name] != f]
            clf = make(rest)
            fp = Predictions.empty()
            for c in test:
                predict_clip(emb[c.name], clf, cfg, fp)
                predict_clip(emb[c.name], clf, cfg, pooled)
            per_fold.append(fp)
        rows[name] = summarise(per_fold, pooled)
        rows[name]["confusion_crop"] = confusion(pooled, "crop")
        rows[name]["confusion_track"] = confusion(pooled, "track")
        return pooled

    evaluate("shipped", val, lambda rest: shipped)
    if with_train:
        evaluate(
            "train-protos, cal out-of-fold",
            val,
            lambda rest: make_classifier(train_e, [emb[c.name] for c in rest]),
        )
    # The breakdowns below are of this row: it needs nothing but the validation clips.
    pooled = evaluate(
        "fold-protos, cal out-of-fold",
        val,
        lambda rest: make_classifier([emb[c.name] for c in rest], [emb[c.name] for c in rest]),
    )
    if with_all:
        allp = evaluate(
            "all clips",
            train + val,
            lambda rest: make_classifier([emb[c.name] for c in rest], [emb[c.name] for c in rest]),
        )
        val_names = {c.name for c in val}
        for part, keep in (
            ("all clips: held-out val clips", True),
            ("all clips: held-out train clips", False),
        ):
            sub = Predictions.empty()
            for i, c in enumerate(allp.crop_clip):
                if (c in val_names) == keep:
                    sub.crop_true.append(allp.crop_true[i])
                    sub.crop_pred.append(allp.crop_pred[i])
                    sub.crop_clip.append(c)
                    sub.crop_size.append(allp.crop_size[i])
            for i, c in enumerate(allp.track_clip):
                if (c in val_names) == keep:
                    sub.track_true.append(allp.track_true[i])
                    sub.track_pred.append(allp.track_pred[i])
                    sub.track_clip.append(c)
            rows[part] = {lv: summarise([sub], sub)[lv] for lv in ("crop", "track")}
    counts = {
        split: {
            cls: {
                "clips": sum(c.cls == cls for c in clips),
                "tracks": sum(
                    sum(1 for t, n in emb[c.name].track_frames.items() if n >= MIN_TRACK_FRAMES)
                    for c in clips
                    if c.cls == cls and c.name in emb
                ),
                "crops": int(sum(len(emb[c.name]) for c in clips if c.cls == cls and c.name in emb)),
            }
            for cls in CLASS_NAMES
        }
        for split, clips in (("train", train), ("val", val))
    }
    dist = {}
    for b in ("CLOSE", "MEDIUM", "DISTANT"):
        sel = [i for i, c in enumerate(pooled.crop_clip) if info[c].distance_bin == b]
        if sel:
            t = np.array(pooled.crop_true)[sel]
            p = np.array(pooled.crop_pred)[sel]
            dist[b] = {
                "n": len(sel),
                "macro_f1": per_class_f1(t, p)["macro_f1"],
                "accuracy": round(float(np.mean(t == p)), 3),
            }
    return {
        "modality": modality,
        "folds": k,
        "rows": rows,
        "counts": counts,
        "size_breakdown": size_breakdown(pooled),
        "distance_breakdown": dist,
        "shipped_calibration": {"threshold": shipped.unknown_threshold, "temperature": shipped.temperature},
    }


def markdown(res: dict) -> str:
    """The tables of the model card's k-fold section."""
    m = res["modality"]
    lines = [
        f"{m.upper()}, {res['folds']} folds grouped by clip:",
        "",
        "| protocol | per crop: fold mean ± sd | pooled [90 % by clip] | per track: fold mean ± sd "
        "| pooled [90 % by clip] | per-class F1 per track (drone, bird, airplane, helicopter) |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in res["rows"].items():
        c, t = r["crop"], r["track"]
        pc = ", ".join(f"{t['per_class_f1'][n]:.2f}" for n in CLASS_NAMES)
        cells = []
        for v in (c, t):
            lo, hi = v["pooled_90"]
            cells.append(f"{v['mean']:.3f} ± {v['sd']:.3f} | {v['pooled_macro_f1']:.3f} [{lo:.2f}, {hi:.2f}]")
        lines.append(f"| {name} | {cells[0]} | {cells[1]} | {pc} |")
    lines += [
        "",
        "| split | " + " | ".join(f"{c} clips / tracks / crops" for c in CLASS_NAMES) + " |",
        "|---|" + "---|" * 4,
    ]
    for split, row in res["counts"].items():
        lines.append(
            f"| {split} | "
            + " | ".join(f"{v['clips']} / {v['tracks']} / {v['crops']}" for v in row.values())
            + " |"
        )
    lines += [
        "",
        "| longest box side | crops | accuracy | "
        + " | ".join(f"{c} recall (n)" for c in CLASS_NAMES)
        + " |",
        "|---|---|---|" + "---|" * 4,
    ]
    for b, row in res["size_breakdown"].items():
        cells = [("-" if row[c][1] is None else f"{row[c][1]:.2f}") + f" ({row[c][0]})" for c in CLASS_NAMES]
        acc = "-" if row["accuracy"] is None else f"{row['accuracy']:.2f}"
        lines.append(f"| {b} | {row['n']} | {acc} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modality", choices=["rgb", "ir"], required=True)
    ap.add_argument("--folds", type=int, default=5)
    ap.add_argument("--cache", type=Path, default=Path("work/kfold/cache"), help="embedding cache folder")
    ap.add_argument(
        "--no-all-clips", action="store_true", help="skip the fold over training + validation clips"
    )
    ap.add_argument(
        "--val-only",
        action="store_true",
        help="validation clips alone (no rows that need the training clips)",
    )
    ap.add_argument("--out", type=Path, help="write the JSON here")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    res = run(
        args.modality,
        args.folds,
        args.cache,
        ClassifierConfig(),
        with_all=not args.no_all_clips,
        with_train=not args.val_only,
    )
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(res, indent=1))
    print(markdown(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
