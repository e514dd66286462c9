"""Check that a tracker change keeps behaviour: every frame's tracks, before and after, field by field.

A speed change to the tracker must not move a single ID. ``dump`` replays recordings made with
``bench.tracker_replay record`` through the tracker importable now and writes each frame's output
tracks (ID, state, box, score, age, hits, frames since update, velocity); ``compare`` replays them
again and reports the first difference, and the largest box difference where IDs and states agree.

    python -m bench.replay_identity dump work/rec/sim.pkl --out work/rec/sim.ref.pkl   # old code
    python -m bench.replay_identity compare work/rec/sim.pkl --reference work/rec/sim.ref.pkl

Run ``dump`` from a checkout of the old code (with this file copied into its ``bench/``), so the
reference is what that code produced. Reference files are pickles: load only files you made.
"""

from __future__ import annotations

import argparse
import pickle
import sys
from pathlib import Path
from typing import Any

import numpy as np

from bench.tracker_replay import _base_settings, load, tracker_config
from perception.tracking import ByteTracker

# (track_id, state name, box xyxy, score, age, hits, time_since_update, velocity)
FrameTracks = list[tuple[int, str, tuple[float, ...], float, int, int, int, tuple[float, float]]]


def replay_tracks(
    path: Path, settings: list[str] | None = None, defaults: bool = False
) -> dict[str, list[FrameTracks]]:
    """Every frame's output tracks of every recording in ``path`` under its own tracker settings
    (``defaults``: today's default settings, for recordings made by older code)."""
    recs = load(path)
    cfg = tracker_config(_base_settings(recs, defaults), settings or [])
    out: dict[str, list[FrameTracks]] = {}
    for name, r in recs.items():
        tracker = ByteTracker(cfg)
        frames: list[FrameTracks] = []
        for dets, H, ts, size in r.inputs:  # noqa: N806
            frames.append(
                [
                    (
                        int(t.track_id),
                        t.state.name,
                        tuple(float(v) for v in np.asarray(t.box, dtype=float)),
                        float(t.score),
                        int(t.age),
                        int(t.hits),
                        int(t.time_since_update),
                        (float(t.velocity[0]), float(t.velocity[1])),
                    )
                    for t in tracker.update(dets, H, ts, size)
                ]
            )
        out[name] = frames
    return out


def compare(ref: dict[str, list[FrameTracks]], new: dict[str, list[FrameTracks]]) -> tuple[list[str], float]:
    """Differences (empty: identical IDs, states, ages, hits and scores on every frame) and the
    largest absolute difference of any box or velocity coordinate."""
    problems: list[str] = []
    worst = 0.0
    for name in sorted(set(ref) | set(new)):
        if name not in ref or name not in new:
            problems.append(f"{name}: only in {'reference' if name in ref else 'new replay'}")
            continue
        a, b = ref[name], new[name]
        if len(a) != len(b):
            problems.append(f"{name}: {len(a)} frames vs {len(b)}")
            continue
        for f, (ta, tb) in enumerate(zip(a, b, strict=True)):
            ka = [(t[0], t[1], t[3], t[4], t[5], t[6]) for t in ta]
            kb = [(t[0], t[1], t[3], t[4], t[5], t[6]) for t in tb]
            if ka != kb:
                problems.append(f"{name} frame {f}: tracks {ka} vs {kb}")
                break
            for x, y in zip(ta, tb, strict=True):
                d = np.abs(np.subtract(x[2] + x[7], y[2] + y[7]))
                worst = max(worst, float(np.nanmax(d)) if d.size else 0.0)
    return problems, worst


def main(argv: list[str] | None = None) -> int:
    """``dump`` / ``compare`` command line (see the module docstring)."""
    p = argparse.ArgumentParser(prog="python -m bench.replay_identity", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("dump", help="write every frame's output tracks of a replay")
    d.add_argument("recording")
    d.add_argument("--out", required=True)
    c = sub.add_parser("compare", help="replay again and compare with a dump")
    c.add_argument("recording")
    c.add_argument("--reference", required=True)
    c.add_argument("--box-tol", type=float, default=0.0, help="largest box difference accepted, px")
    for q in (d, c):
        q.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="tracker setting")
        q.add_argument(
            "--defaults", action="store_true", help="today's default settings, not the recording's"
        )
    args = p.parse_args(argv)
    try:
        tracks = replay_tracks(Path(args.recording), args.set, args.defaults)
        if args.cmd == "dump":
            tmp = Path(args.out + ".tmp")
            with open(tmp, "wb") as f:
                pickle.dump(tracks, f, protocol=pickle.HIGHEST_PROTOCOL)
            tmp.replace(args.out)
            n = sum(len(v) for v in tracks.values())
            print(f"{len(tracks)} recordings, {n} frames -> {args.out}")
            return 0
        with open(args.reference, "rb") as f:
            ref: dict[str, Any] = pickle.load(f)  # noqa: S301 - a dump made by this command
    except (OSError, ValueError, pickle.UnpicklingError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    problems, worst = compare(ref, tracks)
    n = sum(len(v) for v in tracks.values())
    rows = sum(len(fr) for v in tracks.values() for fr in v)
    for line in problems[:20]:
        print(line)
    same = not problems and worst <= args.box_tol
    verdict = "identical" if same else ("IDs/states identical, boxes differ" if not problems else "DIFFERENT")
    print(f"{len(tracks)} recordings, {n} frames, {rows} track rows: {verdict}", end="")
    print(f"; max box/velocity diff {worst:.3g} px")
    return 0 if same else 1


if __name__ == "__main__":
    from bench.replay_identity import main as _main

    raise SystemExit(_main())
