"""How far one scenario's HOTA moves when the tracker's input moves by less than any sensor resolves.

The ego-motion floor of ``bench ablation`` compares two replays of each recorded scenario (imu+flow
against no homography) and calls a cell under 0.98 a loss. A cell whose outcome turns on a knife edge,
such as two look-alike targets whose boxes merge and part again, can go either way on any change of
input, however small. This bench measures how often that happens when nothing but noise differs. It
replays the same imu+flow recordings again with every frame's homography followed by a random
translation of ``--sigma-px`` per axis (a fresh draw each frame, ``--draws`` seeded draws), and counts
the cells that fall under the floor against the unperturbed replay. Set against the imu+flow-vs-none
count on the same cells, it says how much of that count is the comparison's own noise.

    python -m bench.cell_noise work/rec/fresh --sigma-px 0.2 --draws 3

The comparison is the ablation's: trackeval HOTA per scenario, ratio ``a / b`` (1 where both are 0).
"""

from __future__ import annotations

import argparse
import statistics
import sys
from dataclasses import dataclass
from pathlib import Path

from bench.ablation import BAR_FLOOR as FLOOR
from bench.ablation import _ratio as ratio
from bench.common import md_table
from common.argtypes import number
from common.errors import EyeInSkyError


@dataclass(frozen=True)
class Cell:
    """One scenario of one recording: its HOTA (in %) under each replay."""

    recording: str
    scenario: str
    moving: bool  # the camera turns or pans (``bench.trackers.group_of``), else it hovers
    hota: dict[str, float]  # replay name -> HOTA


def measure(paths: list[Path], sigma_px: float, draws: int, settings: list[str] | None = None) -> list[Cell]:
    """Replay each recording as recorded, without homographies, and ``draws`` times jittered."""
    from app.config import load_app_config
    from bench.accuracy import tracking_report
    from bench.tracker_replay import jittered, load, replay, tracker_config, without_motion
    from bench.trackers import group_of

    cfg = tracker_config(load_app_config(None, {}).tracker.model_dump(), settings or [])
    cells = []
    for path in paths:
        comp = load(path)
        arms = {"imu+flow": comp, "none": without_motion(comp)}
        arms.update({f"jitter {k}": jittered(comp, sigma_px, k) for k in range(draws)})
        reps = {k: tracking_report(replay(v, cfg)).per_sequence for k, v in arms.items()}
        for n, rec in comp.items():
            hota = {k: 100 * r[n].hota for k, r in reps.items()}
            cells.append(Cell(path.name, n, group_of(rec) == "moving", hota))
    return cells


def _first(pair: tuple) -> float:
    return pair[0]


def summary(cells: list[Cell], draws: int) -> tuple[dict, str]:
    """Cells under the floor for imu+flow against none, and for each jittered replay against imu+flow."""
    comparisons = {"imu+flow / none": ("imu+flow", "none")}
    comparisons.update({f"jitter {k} / imu+flow": (f"jitter {k}", "imu+flow") for k in range(draws)})
    data: dict = {"cells": len(cells), "comparisons": {}}
    rows, listed = [], []
    for label, (a, b) in comparisons.items():
        groups = {"moving": [c for c in cells if c.moving], "static": [c for c in cells if not c.moving]}
        row = [label]
        under_all = []
        for group in ("moving", "static"):
            rs = [(ratio(c.hota[a], c.hota[b]), c) for c in groups[group]]
            under = [(r, c) for r, c in rs if r < FLOOR]
            over = [r for r, _ in rs if r > 1 / FLOOR]
            # The ratio of the mean HOTA, not the mean of the ratios: a cell that one replay loses
            # entirely (HOTA 0) would make the latter unbounded.
            means = [statistics.mean(c.hota[k] for c in groups[group]) for k in (a, b)] if rs else None
            row += [f"{len(under)} / {len(rs)}", len(over), ratio(*means) if means else "-"]
            under_all += under
        data["comparisons"][label] = {
            "under": [(c.recording, c.scenario, r) for r, c in under_all],
            "worst": min((r for r, _ in under_all), default=1.0),
        }
        rows.append(row)
        if under_all:
            listed.append(
                f"- {label}: "
                + ", ".join(f"{c.scenario} {c.recording} {r:.3f}" for r, c in sorted(under_all, key=_first))
            )
    headers = ["replay / against"]
    for group in ("moving", "static"):
        headers += [
            f"{group}: cells < {FLOOR}",
            f"{group}: cells > 1/{FLOOR}",
            f"{group}: ratio of mean HOTA",
        ]
    md = (
        f"## Per-cell HOTA ratios ({len(cells)} scenario cells)\n\n"
        + md_table(headers, rows)
        + ("\n\nCells under the floor:\n" + "\n".join(listed) if listed else "")
    )
    return data, md


def main(argv: list[str] | None = None) -> int:
    """Command-line entry: print the table for the recordings given."""
    p = argparse.ArgumentParser(prog="python -m bench.cell_noise", description=__doc__.split("\n\n")[0])
    p.add_argument("recordings", nargs="+", help="PREFIX_imuflow_sSEED.pkl files or folders of them")
    p.add_argument(
        "--sigma-px",
        type=number(0.0, lo_open=True),
        default=0.2,
        help="standard deviation of the translation added to each frame's homography, px per axis",
    )
    p.add_argument("--draws", type=number(1, integer=True), default=3, help="jittered replays per recording")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="tracker setting")
    args = p.parse_args(argv)
    paths: list[Path] = []
    for item in map(Path, args.recordings):
        paths += sorted(item.glob("*_imuflow_s*.pkl")) if item.is_dir() else [item]
    try:
        if not paths:
            raise EyeInSkyError(f"no *_imuflow_s*.pkl recordings in {', '.join(args.recordings)}")
        cells = measure(paths, args.sigma_px, args.draws, args.set)
    except (EyeInSkyError, ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(summary(cells, args.draws)[1])
    return 0


if __name__ == "__main__":
    sys.exit(main())
