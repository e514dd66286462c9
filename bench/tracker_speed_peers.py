"""Our tracker and the peer trackers timed on ``bench targets``' scene, in the same process and under the
same conditions between two calls.

``bench targets`` reports the track stage as the pipeline sees it: the classifier's encoder runs
between two tracker calls, and what a tracker costs then depends on how much of its code and data
are still in the caches. On a shared host the caches also decay while the core waits (other guests
run on it), so the same code costs more the longer the gap, whatever ran in it. A bar on that
figure is a bar on the host as much as on the tracker; this bench puts the peers beside ours in the
same three conditions, so the comparison is of trackers:

- ``back-to-back``: nothing between two calls (the code's own cost, caches warm);
- ``encoder``: the classifier's encoder embeds one crop per target between calls, as in
  ``bench targets`` and in the pipeline;
- ``idle``: the thread sleeps ``--idle-ms`` between calls (a frame period with the core given away);
- ``spin`` (asked for with ``--conditions``): the thread spins on the clock for ``--idle-ms``, keeping
  the core and touching almost no memory. If the tracker is slower after it than back to back, what
  evicted its code and data was not our work but the time that passed on a shared core.

Peers need the optional ``peers`` extra (see docs/TRACKING.md); without it only ours is timed::

    PYTHONPATH=$PWD .venv-peers/bin/python -m bench.tracker_speed_peers --targets 20 --rounds 3

Conditions and trackers are interleaved round by round; the table gives per tracker and condition
the median over rounds of each round's per-frame wall p50 (µs), and the tracks each ended with.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from app.config import load_app_config
from bench.common import md_table
from bench.tracker_alone import WARMUP, scene
from perception.types import Homography

CONDITIONS = ("back-to-back", "encoder", "idle", "spin")
DEFAULT_CONDITIONS = CONDITIONS[:3]
DEFAULT_PEERS = (
    "trackers ByteTrack",
    "trackers ByteTrack+H",
    "boxmot ByteTrack",
    "boxmot BotSort+H",
    "norfair+H",
)


def gap_work(condition: str, n: int, idle_ms: float, encoder: Any) -> Callable[[], None]:
    """What runs between two tracker calls under ``condition``."""
    if condition == "back-to-back":
        return lambda: None
    if condition == "idle":
        return lambda: time.sleep(idle_ms / 1e3)
    if condition == "spin":

        def spin() -> None:
            end = time.perf_counter() + idle_ms / 1e3
            while time.perf_counter() < end:
                pass

        return spin
    if condition == "encoder":
        if encoder is None:
            raise ValueError("the encoder condition needs the classifier's encoder model")
        crops = [np.random.default_rng(k).integers(0, 255, (20, 30, 3), dtype=np.uint8) for k in range(n)]
        return lambda: encoder.embed(crops)
    raise ValueError(f"unknown condition {condition!r}; known: {CONDITIONS}")


def time_tracker(tracker: Any, frames: list, between: Callable[[], None]) -> tuple[float, list]:
    """Per-frame wall p50 in seconds after the warm-up, and what the tracker reported on the last frame."""
    still, times, out = Homography.identity(), [], []
    for i, dets in enumerate(frames):
        between()
        t0 = time.perf_counter()
        out = tracker.update(dets, still, i / 30.0, (640, 512))
        t1 = time.perf_counter()
        if i >= WARMUP:
            times.append(t1 - t0)
    return float(np.median(times)), list(out)


def factories(cfg: Any, peers: list[str]) -> dict[str, Callable[[], Any]]:
    """A fresh-tracker factory per name: ours and each installed peer asked for."""
    from bench.trackers import PEERS, Ours, available_peers

    have = set(available_peers())
    out: dict[str, Callable[[], Any]] = {"ours": lambda: Ours(cfg, 30.0)}
    for name in peers:
        if name not in PEERS:
            raise ValueError(f"unknown peer {name!r}; known: {list(PEERS)}")
        if name in have:
            out[name] = lambda name=name: PEERS[name](30.0, cfg)
    return out


def run(
    n: int, frames: int, rounds: int, idle_ms: float, peers: list[str], conditions=DEFAULT_CONDITIONS
) -> tuple[dict[str, dict[str, list[float]]], dict[str, int]]:
    """Every tracker under every condition, ``rounds`` times interleaved: per tracker and condition the
    per-round wall p50s (µs), and per tracker the tracks it reported on the last frame."""
    app = load_app_config(None, {"runtime": {"progress": False}})
    encoder = None
    if "encoder" in conditions:
        from app.runtime.build import NoClassifier, build_classifier

        clf = build_classifier(app, "rgb")
        encoder = None if isinstance(clf, NoClassifier) else clf.encoder
    makers = factories(app.tracker, peers)
    data = scene(n, WARMUP + frames)
    times: dict[str, dict[str, list[float]]] = {name: {c: [] for c in conditions} for name in makers}
    tracks: dict[str, int] = {}
    for _ in range(rounds):
        for c in conditions:
            between = gap_work(c, n, idle_ms, encoder)
            for name, make in makers.items():
                p50, last = time_tracker(make(), data, between)
                tracks[name] = len(last)
                times[name][c].append(p50 * 1e6)
    return times, tracks


def table(times: dict[str, dict[str, list[float]]], tracks: dict[str, int]) -> str:
    """Markdown: one row per tracker, the median over rounds per condition."""
    conditions = list(next(iter(times.values())))
    rows = [
        [name, tracks[name], *(round(float(np.median(per[c]))) for c in conditions)]
        for name, per in times.items()
    ]
    return md_table(["tracker", "tracks", *(f"{c} µs" for c in conditions)], rows)


def main(argv: list[str] | None = None) -> int:
    """Command line (see the module docstring)."""
    p = argparse.ArgumentParser(
        prog="python -m bench.tracker_speed_peers", description=__doc__.split("\n\n")[0]
    )
    p.add_argument("--targets", type=int, default=20, help="targets in the scene")
    p.add_argument("--frames", type=int, default=150, help="timed frames per run")
    p.add_argument("--rounds", type=int, default=3, help="interleaved rounds (the median is reported)")
    p.add_argument(
        "--idle-ms", type=float, default=10.0, help="the idle and spin conditions' gap between calls"
    )
    p.add_argument(
        "--conditions",
        default=",".join(DEFAULT_CONDITIONS),
        help=f"comma-separated, of {', '.join(CONDITIONS)}",
    )
    p.add_argument("--peers", default=",".join(DEFAULT_PEERS), help="comma-separated peer names, or none")
    args = p.parse_args(argv)
    peers = [] if args.peers == "none" else [s.strip() for s in args.peers.split(",") if s.strip()]
    conditions = tuple(c.strip() for c in args.conditions.split(",") if c.strip())
    if unknown := [c for c in conditions if c not in CONDITIONS]:
        p.error(f"unknown condition(s) {unknown}; known: {', '.join(CONDITIONS)}")
    times, tracks = run(args.targets, args.frames, args.rounds, args.idle_ms, peers, conditions)
    missing = [s for s in peers if s not in times]
    print(
        f"## Tracker cost by what runs between calls ({args.targets} targets, {args.frames} frames, "
        f"median of {args.rounds} rounds; idle / spin = {args.idle_ms:g} ms asleep / spinning)\n"
    )
    print(table(times, tracks))
    if missing:
        print(f"\n(not installed, not timed: {', '.join(missing)})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
