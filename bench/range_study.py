"""What drives the range error on the simulator: record what ranging saw once, score variants offline.

The range is the pipeline's last stage (it changes no box, track or class), so one run per seed and
camera records, for every track box paired with a ground-truth box (IoU >= 0.5, ``bench.class_range``):
the track's label, class scores and lock, the box's angular width and height, the ground-truth box,
class, true range and the target's declared size. Any geometry setting (size priors, which extent is
matched, a box-size correction) is then scored by recomputing ``TargetGeometry.estimate_range`` on
those records; with the run's own settings it reproduces the bench's numbers.

    python -m bench.range_study record --seeds 0,1,2,3,4 --out work/range
    python -m bench.range_study score --dumps work/range --config configs/profiles/sim.yaml
"""

from __future__ import annotations

import argparse
import math
import pickle
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bench.class_range import pairs, track_classes
from perception.geometry.config import GeometryConfig
from perception.geometry.target import TargetGeometry
from perception.types import UNKNOWN_LABEL, CameraIntrinsics

SCENARIOS = ["M2", "X1", "X2", "X3", "S4"]


@dataclass
class RangePair:
    """One track box paired with its ground truth on one frame."""

    scenario: str
    frame: int
    track_id: int
    gt_id: int
    gt_class: str
    gt_size_m: float
    true_range_m: float
    gt_box: tuple[float, float, float, float]
    box: tuple[float, float, float, float]
    ang_w: float
    ang_h: float
    label: str
    scores: dict[str, float]
    locked: bool
    range_m: float | None
    sigma_m: float | None
    track_right: bool = False  # the track's last label is its ground-truth class (bench.class_range)


class _Recorder:
    """Wraps the geometry stage and keeps what each track's range was computed from."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.rows: dict[tuple[int, int], dict[str, Any]] = {}
        self.fx = None

    def annotate(self, track, frame, attitude, position):
        t = self.inner.annotate(track, frame, attitude, position)
        self.fx = frame.intrinsics.fx
        b = t.bearing
        self.rows[(frame.seq, t.track_id)] = {
            "ang_w": None if b is None else b.angular_width,
            "ang_h": None if b is None else b.angular_height,
            "label": t.label or UNKNOWN_LABEL,
            "scores": dict(t.class_scores or {}),
            "locked": bool(t.class_locked),
        }
        return t


def record(
    seed: int, modality: str, duration_s: float, scenarios: list[str], cfg, bench_out: dict | None = None
) -> tuple[list[RangePair], float]:
    """Run the scenarios once and return their range pairs and the camera's fx; ``bench_out`` gets
    the bench's own per-track class and range figures of the same runs (``class_and_range``)."""
    from bench.accuracy import run_suite
    from sim_fixtures.scenario import get_scenario

    recorders: dict[str, _Recorder] = {}

    def hook(name, pipeline) -> None:
        recorders[name] = pipeline.geometry = _Recorder(pipeline.geometry)

    runs = run_suite(cfg, scenarios, modality, duration_s, seed=seed, on_pipeline=hook)
    if bench_out is not None:
        from bench.class_range import class_and_range

        bench_out.update(class_and_range(runs))
    out: list[RangePair] = []
    fx = 0.0
    for run in runs:
        rec = recorders[run.name]
        fx = rec.fx or fx
        sc = get_scenario(run.name, seed=seed, width=cfg.source.sim_width, height=cfg.source.sim_height)
        size_of = {tg.track_id: tg.model.size_m for tg in sc.spec.scene.targets}
        matched = pairs(run.gt, run.pred)
        right = {t: true == lab for t, (true, lab) in track_classes(run, matched).items()}
        for g, p in matched:
            r = rec.rows.get((p.frame, p.track_id))
            if r is None or r["ang_w"] is None or g.distance_m is None:
                continue
            out.append(
                RangePair(
                    run.name,
                    p.frame,
                    p.track_id,
                    g.track_id,
                    g.label,
                    float(size_of.get(g.track_id, float("nan"))),
                    float(g.distance_m),
                    tuple(g.box),
                    tuple(p.box),
                    r["ang_w"],
                    r["ang_h"],
                    r["label"],
                    r["scores"],
                    r["locked"],
                    p.distance_m,
                    run.range_sigma.get((p.frame, p.track_id)),
                    right.get(p.track_id, False),
                )
            )
    return out, fx


def rescore(pairs_: list[RangePair], geo: GeometryConfig, fx: float, box_bias_px: float = 0.0) -> list[tuple]:
    """``(pair, range_m, sigma_m)`` recomputed with ``geo``, per frame (the pairs skip a track's
    unpaired frames, so ``geometry.size_filter`` is not replayed: ``bench.range_floor`` does that);
    ``box_bias_px`` is taken off both box sides' angular extents first (boxes that much too large)."""
    tg = TargetGeometry(
        geo.model_copy(update={"size_filter": geo.size_filter.model_copy(update={"enabled": False})})
    )
    intr = CameraIntrinsics(fx=fx, fy=fx, cx=0.0, cy=0.0, width=1, height=1)
    out = []
    for p in pairs_:
        aw, ah = p.ang_w, p.ang_h
        if box_bias_px:
            aw, ah = max(aw - box_bias_px / fx, 1e-6), max(ah - box_bias_px / fx, 1e-6)
        est = tg.estimate_range(p.label, aw, ah, intr, p.scores, p.locked)
        out.append((p, None if est is None else est.range_m, None if est is None else est.sigma_m))
    return out


def summary(scored: list[tuple]) -> dict[str, Any]:
    """Median relative error of right-class tracks and share within +-2 sigma, overall and per class."""
    err, inside = [], defaultdict(list)
    err_cls = defaultdict(list)
    for p, r, s in scored:
        if r is None or s is None or not (r > 0):
            continue
        inside[p.gt_class].append(abs(math.log(p.true_range_m / r)) <= 2.0 * s / r)
        if p.track_right:
            e = abs(r - p.true_range_m) / p.true_range_m
            err.append(e)
            err_cls[p.gt_class].append(e)
    allin = [v for vs in inside.values() for v in vs]
    return {
        "median_err_right": float(np.median(err)) if err else None,
        "n_right": len(err),
        "inside": float(np.mean(allin)) if allin else None,
        "inside_per_class": {c: float(np.mean(v)) for c, v in sorted(inside.items())},
        "median_err_right_per_class": {c: float(np.median(v)) for c, v in sorted(err_cls.items())},
    }


def load_dumps(folder: Path, modality: str | None = None) -> list[tuple[str, int, list[RangePair], float]]:
    """``(modality, seed, pairs, fx)`` of every dump in ``folder``."""

    class _Unpickler(pickle.Unpickler):
        def find_class(self, module, name):  # dumps written by ``python -m bench.range_study``
            return RangePair if name == "RangePair" else super().find_class(module, name)

    out = []
    for f in sorted(folder.glob("pairs_*.pkl")):
        with f.open("rb") as fh:
            d = _Unpickler(fh).load()
        if modality is None or d["modality"] == modality:
            out.append((d["modality"], d["seed"], d["pairs"], d["fx"]))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record")
    r.add_argument("--seeds", default="0")
    r.add_argument("--modalities", default="rgb,thermal")
    r.add_argument("--duration", type=float, default=6.0)
    r.add_argument("--scenarios", default=",".join(SCENARIOS))
    r.add_argument("--out", type=Path, default=Path("work/range"))
    r.add_argument("--config", help="app config YAML merged over the defaults and the sim profile")
    s = sub.add_parser("score")
    s.add_argument("--dumps", type=Path, default=Path("work/range"))
    s.add_argument(
        "--config", type=Path, help="a YAML whose geometry section is scored (default: the dumps')"
    )
    s.add_argument("--box-bias-px", type=float, default=0.0)
    args = ap.parse_args(argv)
    if args.cmd == "record":
        from app.config import load_app_config

        cfg = load_app_config(args.config, profile="sim")
        args.out.mkdir(parents=True, exist_ok=True)
        for seed in (int(v) for v in args.seeds.split(",")):
            for m in args.modalities.split(","):
                path = args.out / f"pairs_{m}_{seed}.pkl"
                if path.is_file():
                    continue
                bench: dict = {}
                prs, fx = record(seed, m, args.duration, args.scenarios.split(","), cfg, bench)
                tmp = path.with_suffix(".tmp")
                data = {"modality": m, "seed": seed, "pairs": prs, "fx": fx, "bench": bench}
                tmp.write_bytes(pickle.dumps(data))
                tmp.replace(path)
                err, cov = bench.get("range_median_rel_error_right_class"), bench.get("range_inside_2sigma")
                print(f"{path}: {len(prs)} pairs; bench: error {err}, within 2 sigma {cov}", flush=True)
        return 0
    geo = GeometryConfig()
    if args.config:
        import yaml

        geo = GeometryConfig(**(yaml.safe_load(args.config.read_text()).get("geometry") or {}))
    for m, seed, prs, fx in load_dumps(args.dumps):
        print(m, seed, summary(rescore(prs, geo, fx, args.box_bias_px)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
