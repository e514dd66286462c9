"""The tracker's HOTA on tracker-input recordings made with two detectors (A/B), same settings.

Each recording (``bench.tracker_replay record``) holds what one detector handed the tracker on the
suite; replaying them with today's tracker defaults isolates what the detector changes. Prints, per
pair, HOTA / DetA / AssA / LocA / IDSW over all scenarios combined (one trackeval pass) and per
scenario, B minus A.

Usage: ``python -m training.detector_hota_ab A.pkl B.pkl [A2.pkl B2.pkl ...]``
"""

from __future__ import annotations

import argparse
from pathlib import Path


def scores(path: str | Path) -> tuple[dict, dict]:
    """(combined, per-scenario) tracking metrics of one recording replayed at today's defaults."""
    from bench.accuracy import tracking_report
    from bench.tracker_replay import _base_settings, load, tracker_config
    from bench.trackers import Ours, run_tracker

    recs = load(Path(path))
    first = next(iter(recs.values()))
    cfg = tracker_config(_base_settings(recs, True), [])
    fps = float(first.meta.get("fps") or 30.0)
    runs, _, _ = run_tracker(lambda f, c: Ours(c, f), recs, cfg, fps)
    rep = tracking_report(runs)
    return _row(rep.overall), {k: _row(v) for k, v in rep.per_sequence.items()}


def _row(m) -> dict:
    return {
        "HOTA": 100 * m.hota,
        "DetA": 100 * m.deta,
        "AssA": 100 * m.assa,
        "LocA": 100 * m.loca,
        "IDSW": m.idsw,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("recordings", nargs="+", help="pairs: A B [A B ...]")
    args = ap.parse_args(argv)
    if len(args.recordings) % 2:
        ap.error("give recordings in pairs: A B [A B ...]")
    keys = ("HOTA", "DetA", "AssA", "LocA", "IDSW")
    for a, b in zip(args.recordings[::2], args.recordings[1::2], strict=True):
        (oa, pa), (ob, pb) = scores(a), scores(b)
        print(f"\n### {Path(a).name} -> {Path(b).name}\n")
        print("| scenario | " + " | ".join(f"{k} A -> B" for k in keys) + " |")
        print("|---|" + "---|" * len(keys))
        for name, ra, rb in [("all", oa, ob)] + [(n, pa[n], pb[n]) for n in pa if n in pb]:
            cells = [
                f"{ra[k]:.0f} -> {rb[k]:.0f}" if k == "IDSW" else f"{ra[k]:.1f} -> {rb[k]:.1f}" for k in keys
            ]
            print(f"| {name} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
