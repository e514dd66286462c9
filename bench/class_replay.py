"""Record the classifier's inputs of simulated runs once, replay the classify and geometry stages.

The classifier does not feed the tracker, so a run's tracks are the same whatever encoder,
prototypes or vote rule classifies them. ``record`` runs the pipeline over the suite's scenarios and
keeps, per frame, the tracks as the tracker hands them to the classifier, the runtime crop of every
confirmed observed track, the frame's timing and camera, the attitude and position, and the ground
truth. ``replay`` runs :class:`TrackClassifier` and :class:`TargetGeometry` of a configuration over
the recording and scores it with ``bench.class_range`` (per-track class, range error, ±2σ): the
same figures ``eyeinsky bench accuracy`` prints, in seconds instead of minutes.

    python -m bench.class_replay record --seed 5 --out work/clsrec/s5.pkl
    python -m bench.class_replay replay work/clsrec/s5.pkl [--config FILE] [--set classifier.x=y]
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import pickle
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bench.class_range import class_and_range, pairs
from bench.common import SimRun, track_boxes
from perception.classification.crops import square_crop
from perception.classification.voting import TrackClassifier
from perception.geometry.target import TargetGeometry
from perception.types import Frame, Track, TrackState

DEFAULT_SCENARIOS = ("M2", "X1", "X2", "X3", "S4")
# Seeds from here on are the lead's fresh held-out seeds, never rendered by a helper's tool; the
# seeds below it that were looked at before serve as second checks.
HELD_OUT_FROM = 1016


@dataclass
class FrameRecord:
    """What the classify and geometry stages saw on one frame (tracks before classification)."""

    seq: int
    timestamp: float
    modality: str
    intrinsics: Any
    width: int
    height: int
    tracks: list[Track]
    attitude: Any = None
    position: Any = None


@dataclass
class ScenarioRecord:
    """One scenario's frames, crops ((seq, track id) -> uint8 crop) and ground truth."""

    name: str
    gt: Any
    frames: list[FrameRecord] = field(default_factory=list)
    crops: dict[tuple[int, int], np.ndarray] = field(default_factory=dict)
    pred: Any = None  # the recorded run's own output, to check a replay against


class _Recorder:
    """Wraps a pipeline's classifier and geometry to keep their inputs."""

    def __init__(self, inner, geometry, rec: ScenarioRecord, crop_size: int, padding: float, min_px: float):
        self.inner, self.geometry, self.rec = inner, geometry, rec
        self.crop_size, self.padding, self.min_px = crop_size, padding, min_px

    def update(self, frame: Frame, tracks: list[Track]) -> list[Track]:
        snap = [copy.deepcopy(t) for t in tracks]
        self.rec.frames.append(
            FrameRecord(
                frame.seq, frame.timestamp, frame.modality, frame.intrinsics, frame.width, frame.height, snap
            )
        )
        for t in tracks:
            if t.state == TrackState.CONFIRMED and t.time_since_update == 0:
                self.rec.crops[(frame.seq, t.track_id)] = square_crop(
                    frame.image, t.box, self.crop_size, self.padding, self.min_px
                )
        return self.inner.update(frame, tracks)

    def annotate(self, track, frame, attitude, position):
        fr = self.rec.frames[-1]
        fr.attitude, fr.position = attitude, position
        return self.geometry.annotate(track, frame, attitude, position)


def record(cfg, scenarios, modality: str, duration_s: float | None, seed: int) -> list[ScenarioRecord]:
    """Run the suite's ``scenarios`` in ``modality`` ("rgb" | "thermal") and keep the classifier's inputs."""
    from bench.accuracy import run_suite

    recs: list[ScenarioRecord] = []

    def hook(name, pipeline) -> None:
        rec = ScenarioRecord(name, None)
        recs.append(rec)
        size = getattr(getattr(pipeline.classifier, "encoder", None), "input_size", cfg.classifier.crop_size)
        r = _Recorder(
            pipeline.classifier,
            pipeline.geometry,
            rec,
            size,
            cfg.classifier.padding,
            cfg.classifier.min_crop_px,
        )
        pipeline.classifier, pipeline.geometry = r, r

    runs = run_suite(cfg, list(scenarios), modality, duration_s, seed=seed, on_pipeline=hook)
    for rec, run in zip(recs, runs, strict=True):
        rec.gt, rec.pred = run.gt, run.pred
    return recs


class CachedEncoder:
    """An encoder whose embeddings are kept by crop content (a replay embeds each crop once)."""

    def __init__(self, inner) -> None:
        self.inner, self.input_size, self.dim = inner, inner.input_size, inner.dim
        self._cache: dict[bytes, np.ndarray] = {}

    def embed(self, crops: list[np.ndarray]) -> np.ndarray:
        keys = [hashlib.blake2b(c.tobytes(), digest_size=16).digest() for c in crops]
        todo = [i for i, k in enumerate(keys) if k not in self._cache]
        if todo:
            emb = self.inner.embed([crops[i] for i in todo])
            for i, e in zip(todo, emb, strict=True):
                self._cache[keys[i]] = e
        if not keys:
            return np.zeros((0, self.dim), np.float32)
        return np.stack([self._cache[k] for k in keys])


class _ReplayClassifier(TrackClassifier):
    """The runtime's vote over recorded crops."""

    crops_by_key: dict[tuple[int, int], np.ndarray]

    def crop(self, frame: Frame, track: Track) -> np.ndarray:
        return self.crops_by_key[(frame.seq, track.track_id)]


def replay(
    recs: list[ScenarioRecord], cfg, encoder=None, classifier=None, modality: str = "rgb"
) -> list[SimRun]:
    """The classify and geometry stages of ``cfg`` over ``recs``, as :class:`SimRun` objects.

    ``encoder`` / ``classifier`` (a :class:`PrototypeClassifier`) default to the configuration's.
    """
    from evaluation import Sequence
    from perception.classification.voting import build_track_classifier

    if encoder is None or classifier is None:
        from app.runtime.build import REPO_ROOT

        pipe_mod = "rgb" if modality == "rgb" else "ir"
        built = build_track_classifier(cfg.classifier, pipe_mod, root=REPO_ROOT)
        encoder = encoder or CachedEncoder(built.encoder)
        classifier = classifier or built.classifier
    runs = []
    for rec in recs:
        clf = _ReplayClassifier(encoder, classifier, cfg.classifier)
        clf.crops_by_key = rec.crops
        geo = TargetGeometry(cfg.geometry)
        last: dict[int, Track] = {}
        boxes: list = []
        sigma: dict[tuple[int, int], float] = {}
        for fr in rec.frames:
            tracks = [copy.copy(t) for t in fr.tracks]
            for t in tracks:  # the tracker carries the classifier's fields of its last output
                p = last.get(t.track_id)
                t.label, t.label_confidence = (p.label, p.label_confidence) if p else ("unknown", 0.0)
                t.class_scores, t.class_locked = (dict(p.class_scores), p.class_locked) if p else ({}, False)
            image = np.broadcast_to(np.zeros((1, 1, 3), np.uint8), (fr.height, fr.width, 3))
            frame = Frame(image, fr.timestamp, fr.seq, fr.modality, fr.intrinsics)
            tracks = clf.update(frame, tracks)
            tracks = [geo.annotate(t, frame, fr.attitude, fr.position) for t in tracks]
            for t in tracks:
                last[t.track_id] = t
                if t.range is not None and t.state == TrackState.CONFIRMED and t.time_since_update == 0:
                    sigma[(fr.seq, t.track_id)] = float(t.range.sigma_m)
            boxes.extend(track_boxes(fr.seq, tracks))
        n = rec.gt.num_frames
        runs.append(SimRun(rec.name, rec.gt, Sequence(rec.name, boxes, num_frames=n), None, {}, sigma))
    return runs


def implied_sizes(recs: list[ScenarioRecord]) -> dict[str, list[float]]:
    """Per true class, the target size the tracker's boxes imply: true range x the box's angular size
    (its longer side, as ``geometry.size_measure: max``), on every frame a box pairs with a target."""
    import math

    out: dict[str, list[float]] = {}
    for rec in recs:
        fx = {fr.seq: fr.intrinsics.scaled_to(fr.width, fr.height).fx for fr in rec.frames}
        for g, p in pairs(rec.gt, rec.pred):
            if g.distance_m is None or not g.distance_m > 0 or p.frame not in fx:
                continue
            x1, y1, x2, y2 = p.box
            theta = 2.0 * math.atan(max(x2 - x1, y2 - y1) / (2.0 * fx[p.frame]))
            out.setdefault(g.label, []).append(g.distance_m * 2.0 * math.tan(theta / 2.0))
    return out


def fit_size_priors(
    sizes: dict[str, list[float]], min_pairs: int = 100
) -> dict[str, tuple[float, float, int]]:
    """Log-normal fit per class of :func:`implied_sizes` (classes with ``min_pairs`` or more):
    ``(median size m, relative sigma, pairs)``; the sigma is half the 16-84 % range in log size, which a
    few boxes merged with a neighbour do not inflate as a standard deviation would."""
    out = {}
    for c, v in sorted(sizes.items()):
        if len(v) < min_pairs:
            continue
        lv = np.log(np.asarray(v, np.float64))
        p16, p50, p84 = np.percentile(lv, [16, 50, 84])
        out[c] = (float(np.exp(p50)), float((p84 - p16) / 2.0), len(v))
    return out


def summary_line(runs: list[SimRun], geometry=None, intrinsics=None) -> str:
    """Tracks right, macro-F1, per-class F1, median range error (right class), ±2σ share, per scenario;
    with ``geometry`` and ``intrinsics``, each class's range error and its floor (``class_and_range``)."""
    cr = class_and_range(runs, geometry, intrinsics)

    def pct(v):
        return "-" if v is None else f"{100 * v:.1f} %"

    f1 = "-" if cr["class_macro_f1"] is None else f"{cr['class_macro_f1']:.3f}"
    per = ", ".join(f"{c} {v:.2f}" for c, v in cr["class_f1"].items())
    scen = "; ".join(
        f"{n}: " + ", ".join(f"{c} {k}/{m}" for c, (k, m) in sc["per_class"].items())
        for n, sc in cr["per_scenario"].items()
    )
    floor = cr.get("range_floor_right_class_per_class") or {}
    per_err = ", ".join(
        f"{c} {pct(v)}" + (f" (floor {pct(floor[c])})" if c in floor else "")
        for c, v in cr["range_median_rel_error_right_class_per_class"].items()
    )
    floor_all = f", floor {pct(cr['range_floor_right_class'])}" if cr.get("range_floor_right_class") else ""
    return (
        f"{cr['tracks_right']}/{cr['tracks']} right, macro-F1 {f1} ({per}); range error "
        f"{pct(cr['range_median_rel_error_right_class'])}{floor_all}, ±2σ {pct(cr['range_inside_2sigma'])}"
        f"\n  range error per class: {per_err}\n  {scen}"
    )


def _parse_set(items: list[str]) -> dict:
    import yaml

    out: dict = {}
    for item in items:
        key, _, val = item.partition("=")
        d = out
        *head, last = key.split(".")
        for k in head:
            d = d.setdefault(k, {})
        d[last] = yaml.safe_load(val)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record", help="run the suite's scenarios and keep the classifier's inputs")
    r.add_argument("--seed", type=int, required=True)
    r.add_argument("--scenarios", default=",".join(DEFAULT_SCENARIOS))
    r.add_argument("--duration", type=float, default=6.0)
    r.add_argument("--modalities", default="rgb,thermal")
    r.add_argument("--fps", type=float, help="render at this frame rate (default: the sim profile's)")
    r.add_argument("--out", required=True, help="pickle written (one per seed)")
    f = sub.add_parser("priors", help="size priors fitted to the boxes of recordings (training seeds)")
    f.add_argument("recordings", nargs="+")
    f.add_argument("--min-pairs", type=int, default=100, help="fewer paired boxes keep a class out")
    p = sub.add_parser("replay", help="classify and range a recording with a configuration")
    p.add_argument("recordings", nargs="+")
    p.add_argument("--config", help="configuration file over the sim profile")
    p.add_argument("--set", action="append", default=[], help="dotted.key=value overrides")
    p.add_argument("--errors", action="store_true", help="list the wrong tracks, one by one, and why")
    p.add_argument("--crops", action="store_true", help="per-crop recall by class and box size (no vote)")
    args = ap.parse_args(argv)
    from app.config import load_app_config

    if args.cmd == "record":
        if args.seed >= HELD_OUT_FROM:
            print(
                f"seeds >= {HELD_OUT_FROM} are the lead's fresh held-out seeds: not recorded here",
                file=sys.stderr,
            )
            return 2
        over: dict = {"runtime": {"progress": False}}
        if args.fps:
            over["source"] = {"fps": args.fps}
        cfg = load_app_config(None, over, profile="sim")
        data = {
            m: record(cfg, args.scenarios.split(","), m, args.duration, args.seed)
            for m in args.modalities.split(",")
        }
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(".tmp")
        with open(tmp, "wb") as f:
            pickle.dump(
                {"seed": args.seed, "duration": args.duration, "fps": cfg.source.fps, "modalities": data}, f
            )
        tmp.replace(out)  # never a torn recording
        print(f"-> {out}")
        return 0
    if args.cmd == "priors":
        sizes: dict[str, list[float]] = {}
        for path in args.recordings:
            with open(path, "rb") as fh:
                data = pickle.load(fh)
            if not 100 <= data["seed"] <= 999:
                print(f"{path}: seed {data['seed']}: priors are fitted on training seeds 100-999 only")
                return 2
            for recs in data["modalities"].values():
                for c, v in implied_sizes(recs).items():
                    sizes.setdefault(c, []).extend(v)
        print("geometry:\n  size_measure: max\n  size_priors:")
        for c, (size, sig, n) in fit_size_priors(sizes, args.min_pairs).items():
            print(f"    {c}: {{size_m: {size:.2f}, sigma_rel: {sig:.2f}}}  # {n} boxes")
        return 0
    cfg = load_app_config(
        args.config, {"runtime": {"progress": False}, **_parse_set(args.set)}, profile="sim"
    )
    models: dict[str, tuple] = {}
    for path in args.recordings:
        with open(path, "rb") as f:
            data = pickle.load(f)
        for m, recs in data["modalities"].items():
            if m not in models:  # one encoder per camera, its embeddings shared by every recording
                models[m] = _models(cfg, m)
            enc, clf = models[m]
            runs = replay(recs, cfg, enc, clf, modality=m)
            fr = recs[0].frames[0]
            intr = fr.intrinsics.scaled_to(fr.width, fr.height)
            print(f"seed {data['seed']} {m}: {summary_line(runs, cfg.geometry, intr)}")
            if args.crops:
                from bench.class_errors import crop_line, crop_report

                print(f"  {crop_line(crop_report(recs, enc, clf))}")
            if args.errors:
                from bench.class_errors import wrong_tracks

                for w in wrong_tracks(m, recs, runs, enc, clf):
                    print(f"  wrong: {w.line()}")
    return 0


def _models(cfg, modality: str):
    """The configuration's encoder (embeddings cached by crop) and prototypes for ``modality``."""
    from app.runtime.build import REPO_ROOT
    from perception.classification.voting import build_track_classifier

    built = build_track_classifier(cfg.classifier, "rgb" if modality == "rgb" else "ir", root=REPO_ROOT)
    return CachedEncoder(built.encoder), built.classifier


if __name__ == "__main__":
    # Through the package module, so the pickled records name bench.class_replay, not __main__.
    from bench.class_replay import main as _main

    raise SystemExit(_main())
