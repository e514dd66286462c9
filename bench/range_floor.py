"""Where the simulator's range error comes from, per class and box size, from tracker recordings.

Range is ``class size / angular size``. On every frame a track's box pairs with a ground-truth box
(IoU >= 0.5, ``bench.class_range.pairs``) the simulator knows the target's class, its true range and
its visible-extent box, so the error splits into:

- ``own``: the ground-truth box and the target's own size (its implied size, true range x angular
  size, averaged in log over its frames): what pose alone (wing beats, rotor discs turning) costs;
- ``floor``: the ground-truth box and the true class's prior: the class's size spread on top (what no
  box can remove);
- ``box``: the tracker's box and the true class's prior, per frame (``geometry`` as configured, the
  size filter off); ``bias`` / ``spread``: the median and robust spread of log(track extent / true
  extent) (a detector that draws boxes too big has a positive bias);
- ``filtered``: the same through the per-track angular-size filter (``geometry.size_filter``);
- ``pipe``: the range the recorded run reported (its own class, scores and geometry) on the frames of
  tracks whose final class is right (the bench's headline), and ``wrong``: the share of paired frames
  whose track ends with the wrong class.

Errors are medians of ``|r - true| / true``; ``2σ``: share of true ranges inside ``r exp(+-2 s)``
with the true class (``filtered`` with the filter's own spread). It reads the recordings only
(``bench.tracker_replay record``), so a seed takes seconds.

    python -m bench.range_floor work/rec/M_imuflow_s0.pkl work/rec/SX_imuflow_s0.pkl
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from bench.class_range import pairs, track_classes
from perception.geometry.config import GeometryConfig
from perception.geometry.target import TargetGeometry, size_extent
from perception.types import CLASS_NAMES, CameraIntrinsics, Frame, Track, TrackState

SIZE_BINS_PX = (8.0, 16.0, 32.0, 64.0)  # upper edges of the box-size bins (longer side, px)


def size_bin(px: float) -> str:
    """Label of the box-size bin of a box whose longer side is ``px``."""
    lo = 0.0
    for hi in SIZE_BINS_PX:
        if px < hi:
            return f"{lo:g}-{hi:g}"
        lo = hi
    return f">={lo:g}"


BIN_ORDER = [size_bin(v) for v in (0.0, *SIZE_BINS_PX)]


@dataclass
class PairRow:
    """One paired frame: the truth and each way of ranging it."""

    cls: str
    bin: str
    true_m: float
    own_m: float
    floor_m: float
    box_m: float
    box_sigma_m: float
    filt_m: float
    filt_sigma_m: float
    log_box_ratio: float  # log(track extent / ground-truth extent)
    log_filt_ratio: float
    pipe_m: float | None
    right_track: bool
    # Change since the track's previous frame of log(range / true range) (of log(extent / true
    # extent) without a true range): the part of a range's frame-to-frame jitter that is error.
    d_box: float = float("nan")
    d_filt: float = float("nan")


def _extent(tg: TargetGeometry, track: Track) -> float:
    """The angular extent ``geometry.size_measure`` ranges from (rad), after ``annotate``."""
    b = track.bearing
    return size_extent(b.angular_width, b.angular_height, tg.cfg.size_measure)


def _track(tid: int, box, label: str) -> Track:
    return Track(tid, np.asarray(box, float), 1.0, TrackState.CONFIRMED, label, 1.0, {}, label in CLASS_NAMES)


@dataclass
class ScenarioRun:
    """What the decomposition needs of one recorded scenario: truth, reported tracks, camera."""

    name: str
    gt: object  # evaluation.Sequence
    pred: object  # evaluation.Sequence, the recorded run's reported tracks (with their ranges)
    width: int
    height: int
    fps: float
    modality: str
    times: dict[int, float] = field(default_factory=dict)  # frame index -> timestamp, s


def scenario_rows(rec: ScenarioRun, geo: GeometryConfig, hfov: float) -> list[PairRow]:
    """:class:`PairRow` of every paired frame of one recorded scenario (range columns NaN where the
    ground truth has no distance, as on real clips)."""
    w, h = rec.width, rec.height
    intr = CameraIntrinsics.from_hfov(int(w), int(h), hfov)
    image = np.broadcast_to(np.zeros((1, 1, 3), np.uint8), (int(h), int(w), 3))
    off = geo.size_filter.model_copy(update={"enabled": False})
    on = geo.size_filter.model_copy(update={"enabled": True})
    plain = TargetGeometry(geo.model_copy(update={"size_filter": off}))
    filt = TargetGeometry(geo.model_copy(update={"size_filter": on}))

    def frame(i: int) -> Frame:
        return Frame(image, rec.times.get(i, i / rec.fps), i, rec.modality, intr)

    def extent(box, label: str, tid: int, tg: TargetGeometry, f: Frame) -> tuple[float, Track]:
        t = tg.annotate(_track(tid, box, label), f, None, None)
        return _extent(tg, t), t

    matched = pairs(rec.gt, rec.pred)
    run = SimpleNamespace(gt=rec.gt, pred=rec.pred)
    right = {t: true == lab for t, (true, lab) in track_classes(run, matched).items()}
    gt_of = {(p.frame, p.track_id): g for g, p in matched}
    cls_of_track: dict[int, Counter] = defaultdict(Counter)
    for g, p in matched:
        cls_of_track[p.track_id][g.label] += 1
    # The filter sees every box of a track in frame order, paired or not, as the runtime would.
    filtered: dict[tuple[int, int], tuple[float, float]] = {}
    for p in sorted(rec.pred.boxes, key=lambda b: (b.frame, b.track_id)):
        g = gt_of.get((p.frame, p.track_id))
        c = cls_of_track.get(p.track_id)
        label = g.label if g is not None else (c.most_common(1)[0][0] if c else "unknown")
        t = filt.annotate(_track(p.track_id, p.box, label), frame(p.frame), None, None)
        if g is not None and t.range is not None:
            filtered[(p.frame, p.track_id)] = (t.range.range_m, t.range.sigma_m)
    # Each target's own size: true range x its ground-truth angular extent, geometric mean.
    implied: dict[int, list[float]] = defaultdict(list)
    for g in rec.gt.boxes:
        if g.distance_m is not None and g.distance_m > 0 and g.label in geo.size_priors:
            th, _ = extent(g.box, g.label, g.track_id, plain, frame(g.frame))
            implied[g.track_id].append(g.distance_m * 2.0 * math.tan(th / 2.0))
    own_size = {k: math.exp(float(np.mean(np.log(v)))) for k, v in implied.items()}
    nan = float("nan")
    out = []
    prev: dict[int, tuple[int, float, float]] = {}
    for g, p in sorted(matched, key=lambda gp: gp[1].frame):
        fr = filtered.get((p.frame, p.track_id))
        if fr is None or g.label not in geo.size_priors:
            continue
        f = frame(p.frame)
        th_b, tb = extent(p.box, g.label, p.track_id, plain, f)
        th_g, tgt = extent(g.box, g.label, g.track_id, plain, f)
        if tb.range is None or tgt.range is None:
            continue
        prior = geo.size_priors[g.label].size_m
        th_f = 2.0 * math.atan(prior / (2.0 * fr[0]))  # the filtered extent the filtered range used
        true = float(g.distance_m) if g.distance_m is not None and g.distance_m > 0 else nan
        own = own_size[g.track_id] / (2.0 * math.tan(th_g / 2.0)) if g.track_id in own_size else nan
        x1, y1, x2, y2 = g.box
        if math.isfinite(true):
            e_box, e_filt = math.log(tb.range.range_m / true), math.log(fr[0] / true)
        else:
            e_box, e_filt = math.log(th_b / th_g), math.log(th_f / th_g)
        last = prev.get(p.track_id)
        d_box = d_filt = nan
        if last is not None and last[0] == p.frame - 1:
            d_box, d_filt = e_box - last[1], e_filt - last[2]
        prev[p.track_id] = (p.frame, e_box, e_filt)
        out.append(
            PairRow(
                g.label,
                size_bin(max(x2 - x1, y2 - y1)),
                true,
                own,
                tgt.range.range_m,
                tb.range.range_m,
                tb.range.sigma_m,
                fr[0],
                fr[1],
                math.log(th_b / th_g),
                math.log(th_f / th_g),
                p.distance_m,
                right.get(p.track_id, False),
                d_box,
                d_filt,
            )
        )
    return out


def _err(rs: list[float], true: list[float]) -> float:
    return float(np.median(np.abs(np.asarray(rs) - np.asarray(true)) / np.asarray(true)))


def best_constant_error(rs: list[float], true: list[float]) -> float:
    """The lowest median relative error any single rescaling of ``rs`` reaches (a per-class size
    chosen on the scored frames themselves): what no size prior can beat."""
    x = np.log(np.asarray(rs, float) / np.asarray(true, float))
    ks = np.arange(-2.0, 2.0, 0.005)
    errs = np.median(np.abs(np.exp(x[None, :] - ks[:, None]) - 1.0), axis=1)
    return float(errs.min())


def _inside(rs, sig, true) -> float:
    r, s, t = (np.asarray(v, float) for v in (rs, sig, true))
    return float(np.mean(np.abs(np.log(t / r)) <= 2.0 * s / r))


def _spread(v: list[float]) -> float:
    a = np.asarray(v)
    return float(1.4826 * np.median(np.abs(a - np.median(a))))


def cell_stats(rows: list[PairRow]) -> dict[str, float | int | None]:
    """The table's figures for one group of paired frames (range figures None without distances)."""
    out: dict[str, float | int | None] = {
        "n": len(rows),
        "bias": float(np.median([r.log_box_ratio for r in rows])),
        "spread": _spread([r.log_box_ratio for r in rows]),
        "filt_spread": _spread([r.log_filt_ratio for r in rows]),
        "theta_box": float(np.median(np.abs(np.expm1([r.log_box_ratio for r in rows])))),
        "theta_filt": float(np.median(np.abs(np.expm1([r.log_filt_ratio for r in rows])))),
        "wrong": float(np.mean([not r.right_track for r in rows])),
        "jitter_box": _median_abs([r.d_box for r in rows]),
        "jitter_filt": _median_abs([r.d_filt for r in rows]),
    }
    rows = [r for r in rows if math.isfinite(r.true_m)]
    keys = ("own", "floor", "floor_bias", "best", "box", "filtered", "in2s_box", "in2s_filtered")
    out.update(dict.fromkeys((*keys, "pipe_right")))
    if not rows:
        return out
    t = [r.true_m for r in rows]
    right = [r for r in rows if r.right_track and r.pipe_m]
    out.update(
        {
            "own": _err([r.own_m for r in rows], t),
            "floor": _err([r.floor_m for r in rows], t),
            "floor_bias": float(np.median(np.log([r.floor_m / r.true_m for r in rows]))),
            "best": best_constant_error([r.floor_m for r in rows], t),
            "box": _err([r.box_m for r in rows], t),
            "filtered": _err([r.filt_m for r in rows], t),
            "in2s_box": _inside([r.box_m for r in rows], [r.box_sigma_m for r in rows], t),
            "in2s_filtered": _inside([r.filt_m for r in rows], [r.filt_sigma_m for r in rows], t),
            "pipe_right": _err([r.pipe_m for r in right], [r.true_m for r in right]) if right else None,
        }
    )
    return out


def _median_abs(v: list[float]) -> float | None:
    a = np.asarray(v, float)
    a = a[np.isfinite(a)]
    return float(np.median(np.abs(a))) if a.size else None


def _pct(v) -> str:
    return "-" if v is None else f"{100 * v:.1f}"


def _signed(v) -> str:
    return "-" if v is None else f"{v:+.3f}"


COLUMNS = (
    ("pairs", "n", str),
    ("own %", "own", _pct),
    ("floor %", "floor", _pct),
    ("floor bias", "floor_bias", _signed),
    ("best %", "best", _pct),
    ("box %", "box", _pct),
    ("filtered %", "filtered", _pct),
    ("box bias", "bias", _signed),
    ("box spread", "spread", "{:.3f}".format),
    ("θ box %", "theta_box", _pct),
    ("θ filtered %", "theta_filt", _pct),
    ("jitter box %", "jitter_box", _pct),
    ("jitter filtered %", "jitter_filt", _pct),
    ("2σ box %", "in2s_box", _pct),
    ("2σ filtered %", "in2s_filtered", _pct),
    ("pipe (right) %", "pipe_right", _pct),
    ("wrong-class %", "wrong", _pct),
)


def table(rows: list[PairRow]) -> str:
    """Markdown table per class and box size, each class's total and the whole; then the headline
    (right-class tracks only) as the recorded run had it, per frame and filtered."""
    head = "| class | box px | " + " | ".join(c for c, _, _ in COLUMNS) + " |\n"
    head += "|---" * (len(COLUMNS) + 2) + "|\n"
    groups: dict[tuple[str, str], list[PairRow]] = defaultdict(list)
    for r in rows:
        groups[(r.cls, r.bin)].append(r)
        groups[(r.cls, "all")].append(r)
        groups[("all", "all")].append(r)
    lines = []
    for c in [*CLASS_NAMES, "all"]:
        for b in [*BIN_ORDER, "all"]:
            g = groups.get((c, b))
            if not g:
                continue
            s = cell_stats(g)
            name = f"**{c}**" if b == "all" else c
            lines.append(f"| {name} | {b} | " + " | ".join(fmt(s[k]) for _, k, fmt in COLUMNS) + " |")
    foot = headline(rows)
    return head + "\n".join(lines) + (f"\n{foot}" if foot else "")


def headline(rows: list[PairRow]) -> str:
    """One line: the median error of right-class tracks as the recorded run had it, with the true
    class per frame and filtered, and the floor (empty without true ranges)."""
    right = [r for r in rows if r.right_track and math.isfinite(r.true_m)]
    if not right:
        return ""
    t = [r.true_m for r in right]
    piped = [r for r in right if r.pipe_m]
    return (
        f"right-class tracks ({len(right)} pairs): median relative error, the recorded run "
        f"{_pct(_err([r.pipe_m for r in piped], [r.true_m for r in piped]) if piped else None)} %, "
        f"true class per frame {_pct(_err([r.box_m for r in right], t))} %, "
        f"true class filtered {_pct(_err([r.filt_m for r in right], t))} %, "
        f"floor {_pct(_err([r.floor_m for r in right], t))} %"
    )


def load_runs(path: Path) -> list[ScenarioRun]:
    """The scenarios of a ``bench.tracker_replay`` or a ``bench.class_replay`` recording (the
    project's own pickles only)."""
    import pickle

    with open(path, "rb") as f:
        doc = pickle.load(f)  # noqa: S301 - the project's own recordings only (module docstring)
    out = []
    if isinstance(doc, dict) and "modalities" in doc:  # bench.class_replay
        for modality, recs in doc["modalities"].items():
            for r in recs:
                fr, last = r.frames[0], r.frames[-1]
                span = last.timestamp - fr.timestamp
                fps = (last.seq - fr.seq) / span if span > 0 else float(doc.get("fps") or 10.0)
                times = {f.seq: f.timestamp for f in r.frames}
                out.append(ScenarioRun(r.name, r.gt, r.pred, fr.width, fr.height, fps, modality, times))
        return out
    from bench.tracker_replay import load

    for name, r in load(path).items():
        size = next((s for _, _, _, s in r.inputs if s is not None), None)
        if size is not None:
            fps, modality = float(r.meta.get("fps") or 10.0), r.meta.get("modality", "rgb")
            times = {i: float(ts) for i, (_, _, ts, _) in enumerate(r.inputs)}
            out.append(ScenarioRun(name, r.gt, r.pred, int(size[0]), int(size[1]), fps, modality, times))
    return out


def load_rows(
    paths: list[Path], geo: GeometryConfig, hfov: float, scenarios: set[str] | None = None
) -> list[PairRow]:
    """Paired-frame rows of every scenario (of ``scenarios``, when given) of every recording file."""
    rows: list[PairRow] = []
    for path in paths:
        for run in load_runs(path):
            if scenarios is None or run.name in scenarios:
                rows += scenario_rows(run, geo, hfov)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "recordings", nargs="+", type=Path, help="bench.tracker_replay or bench.class_replay recordings (sim)"
    )
    ap.add_argument("--config", help="app config YAML over the defaults and the sim profile")
    ap.add_argument(
        "--profile",
        default="sim",
        choices=("sim", "real"),
        help="configuration profile whose geometry is scored (real: the real-clip recordings of "
        "bench.tracker_replay record-real, which have boxes but no true range)",
    )
    ap.add_argument("--scenarios", help="comma-separated scenario names (default: every one recorded)")
    ap.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="geometry.size_filter.x=y"
    )
    ap.add_argument("--per-file", action="store_true", help="also one headline line per recording file")
    args = ap.parse_args(argv)
    from app.config import load_app_config
    from bench.class_replay import _parse_set

    try:
        cfg = load_app_config(
            args.config, {"runtime": {"progress": False}, **_parse_set(args.set)}, profile=args.profile
        )
        scen = set(args.scenarios.split(",")) if args.scenarios else None
        per_file = {p: load_rows([p], cfg.geometry, cfg.source.hfov_rad, scen) for p in args.recordings}
    except (OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    rows = [r for rs in per_file.values() for r in rs]
    if not rows:
        print("error: no paired frames in these recordings", file=sys.stderr)
        return 1
    print(table(rows))
    if args.per_file:
        for path, rs in per_file.items():
            print(f"{path}: {headline(rs) or 'no paired frames with a true range'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
