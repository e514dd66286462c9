"""Tracker settings compared on a folder of recordings, one row per variant, the way the tracker's
rules are chosen and then checked on held-out seeds (docs/EVALUATION.md).

Each variant is a list of ``key=value`` tracker settings, ``;``-separated, over today's defaults (an
empty string is the defaults). Each variant goes through ``bench ablation``'s replays
(:func:`bench.ablation.run_replays`): the imu+flow recording of every seed and the same without its
homographies. Per variant the table gives:
- per group of recordings (the file prefix: ``rgb``, ``th``, ``T``, ...), the imu+flow HOTA, the mean
  over seeds of each seed's mean over scenarios;
- the summed mean ID switches per scenario, and the scenarios whose mean is over the bar of 1;
- the cells (scenario and seed) under the ego-motion floor (imu+flow under 0.98x none).

With ``--changes`` a second table lists, against the first variant, every cell whose imu+flow HOTA
moved by more than ``--min-change``::

    python -m bench.tracker_variants work/rec/tune --variant "" --variant "low_match_thresh=0.7" \\
        --variant "cost.own_box_ratio=1.3;new_track_thresh=0.5" --changes
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path
from typing import Any

from bench.ablation import BAR_FLOOR, BAR_IDSW, run_replays
from bench.common import md_table
from common.argtypes import number, seed_list
from common.errors import EyeInSkyError


def settings_of(variant: str) -> list[str]:
    """``"a=1;b.c=2"`` -> ``["a=1", "b.c=2"]`` (blank parts dropped)."""
    return [s.strip() for s in variant.split(";") if s.strip()]


def summarise(data: dict[str, Any]) -> dict[str, Any]:
    """One variant's row from :func:`bench.ablation.run_replays`' data: HOTA per group, switches and
    floor cells."""
    hota = {}
    for prefix, by_seed in data["groups"].items():
        per_seed = [statistics.mean(d["hota"]["imu+flow"].values()) for d in by_seed.values()]
        hota[prefix] = statistics.mean(per_seed)
    idsw = data["idsw_mean_per_scenario"]
    return {
        "hota": hota,
        "idsw_sum": sum(idsw.values()),
        "over": {k: idsw[k] for k in data["idsw_over_bar"]},
        "floor_cells": data["cells_under_floor"],
    }


def cell_changes(base: dict[str, Any], other: dict[str, Any], min_change: float) -> list[list]:
    """Rows (group, scenario, seed, base HOTA, variant HOTA) of the imu+flow cells that moved."""
    rows = []
    for prefix, by_seed in base["groups"].items():
        for seed, d in by_seed.items():
            for name, h in d["hota"]["imu+flow"].items():
                h2 = other["groups"][prefix][seed]["hota"]["imu+flow"][name]
                if abs(h2 - h) > min_change:
                    rows.append([prefix, name, seed, f"{h:.2f}", f"{h2:.2f}"])
    return rows


def compare(folder: Path, variants: list[str], seeds: list[int] | None = None) -> tuple[list, list]:
    """Replay every variant on ``folder``: (the summaries, the raw ablation data), in variant order."""
    raw = [run_replays(folder, seeds, settings_of(v))[0] for v in variants]
    return [summarise(d) for d in raw], raw


def table(variants: list[str], rows: list[dict[str, Any]]) -> str:
    """Markdown: one row per variant."""
    groups = list(rows[0]["hota"])
    body = []
    for v, r in zip(variants, rows, strict=True):
        over = ", ".join(f"{k} {x:.1f}" for k, x in r["over"].items()) or "-"
        body.append(
            [
                v or "(defaults)",
                *(f"{r['hota'][g]:.2f}" for g in groups),
                f"{r['idsw_sum']:.1f}",
                over,
                r["floor_cells"],
            ]
        )
    head = [
        "variant",
        *(f"{g} HOTA" for g in groups),
        "IDSW (sum of means)",
        f"over {BAR_IDSW:g}",
        f"cells < {BAR_FLOOR}",
    ]
    return md_table(head, body)


def main(argv: list[str] | None = None) -> int:
    """Command line (see the module docstring)."""
    p = argparse.ArgumentParser(prog="python -m bench.tracker_variants", description=__doc__.split("\n\n")[0])
    p.add_argument(
        "folder", help="a folder of PREFIX_imuflow_sSEED.pkl recordings (bench.tracker_replay record)"
    )
    p.add_argument(
        "--variant",
        action="append",
        metavar="K=V;K=V",
        help="tracker settings over the defaults, ';'-separated; repeat for each variant ('' = defaults; "
        "the first is the baseline of --changes). Default: the defaults alone",
    )
    p.add_argument(
        "--seeds", type=seed_list, help="seeds, e.g. 1065-1069 or 1,3 (default: every seed in the folder)"
    )
    p.add_argument("--changes", action="store_true", help="also list the cells that moved against the first")
    p.add_argument(
        "--min-change", type=number(0.0), default=0.5, help="with --changes: HOTA points a cell must move"
    )
    args = p.parse_args(argv)
    variants = args.variant or [""]
    try:
        rows, raw = compare(Path(args.folder), variants, args.seeds)
    except (EyeInSkyError, ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"## Tracker variants on {args.folder} (imu+flow HOTA, mean over seeds of the scenario mean)\n")
    print(table(variants, rows))
    if args.changes:
        for v, d in zip(variants[1:], raw[1:], strict=True):
            moved = cell_changes(raw[0], d, args.min_change)
            base = variants[0] or "(defaults)"
            print(f"\n### {v or '(defaults)'} against {base}: {len(moved)} cell(s) moved\n")
            if moved:
                print(md_table(["group", "scenario", "seed", "HOTA before", "HOTA after"], moved))
    return 0


if __name__ == "__main__":
    sys.exit(main())
