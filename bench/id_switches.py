"""Where a tracker's ID switches are: each one with its frame, the true object, and the track IDs before
and after.

trackeval's CLEAR metrics count the switches; this finds them, by the same rule. In each frame, true
objects and reported tracks are paired by the Hungarian method over IoU of at least 0.5. A pair that
continues from the previous frame is preferred. A switch is a true object paired with a track other
than the last one it was paired with (in any earlier frame). So the counts here equal the IDSW of
``bench accuracy``, ``bench ablation`` and ``bench trackers`` on the same run. A recording of the tracker's
inputs (``python -m bench.tracker_replay record``) is replayed under today's tracker, or with
``--set`` overrides, and each switch is printed with its cause: since its last pairing the true
object met another (their boxes overlapped, so the detector may have seen one), was out of view, or
stayed in view::

    python -m bench.id_switches work/rec/rgb_imuflow_s1001.pkl --scenarios M7,S8 [--no-homography]
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from common.errors import EyeInSkyError
from evaluation import Sequence
from perception.tracking.costs import iou_matrix

MATCH_IOU = 0.5  # CLEAR's threshold
# Two truths "met" when this share of the smaller box lies inside the other: two targets that close
# are often one detection, and CLEAR then pairs that box with whichever truth it overlaps more.
MET_COVER = 0.5
CAUSES = ("met", "out of view", "in view")


@dataclass(frozen=True)
class IdSwitch:
    """One ID switch: ``truth`` was last paired with track ``before`` (in frame ``before_frame``) and
    is paired with track ``after`` in ``frame``."""

    frame: int
    truth: int
    before: int
    before_frame: int
    after: int
    before_still_reported: bool  # the old track is reported in this frame too (it moved to another object)
    truth_box: tuple[float, float, float, float]
    # Frames since ``before_frame`` in which the truth was not in the ground truth (out of view).
    unseen: int = 0
    met: int | None = None  # another truth it overlapped since ``before_frame`` (see :data:`MET_COVER`)

    @property
    def cause(self) -> str:
        """What happened to the truth since its last pairing: ``met`` another target (the two boxes
        overlapped, so the detector may have seen one), was ``out of view``, or stayed ``in view``."""
        if self.met is not None:
            return "met"
        return "out of view" if self.unseen > 0 else "in view"


def locate(gt: Sequence, pred: Sequence, iou: float = MATCH_IOU) -> list[IdSwitch]:
    """Every ID switch of ``pred`` against ``gt``, in frame order (trackeval CLEAR's pairing rule)."""
    n = gt.frame_count(pred)
    gts, preds = gt.by_frame(n), pred.by_frame(n)
    last: dict[int, tuple[int, int]] = {}  # truth -> (track, frame) of its last pairing
    prev_step: dict[int, int] = {}  # truth -> track paired in the previous frame
    out: list[IdSwitch] = []
    for f in range(n):
        g, p = gts[f], preds[f]
        step: dict[int, int] = {}
        if g and p:
            sim = iou_matrix(np.array([b.box for b in g], float), np.array([b.box for b in p], float))
            cont = np.array([[prev_step.get(a.track_id) == b.track_id for b in p] for a in g])
            score = np.where(sim >= iou - np.finfo(float).eps, 1000.0 * cont + sim, 0.0)
            rows, cols = linear_sum_assignment(-score)
            reported = {b.track_id for b in p}
            for r, c in zip(rows, cols, strict=True):
                if score[r, c] <= np.finfo(float).eps:
                    continue
                truth, track = g[r].track_id, p[c].track_id
                if truth in last and last[truth][0] != track:
                    before, when = last[truth]
                    unseen, met = _since(gts, truth, when, f)
                    out.append(
                        IdSwitch(
                            f, truth, before, when, track, before in reported, tuple(g[r].box), unseen, met
                        )
                    )
                last[truth] = (track, f)
                step[truth] = track
        prev_step = step
    return out


def _since(gts: list, truth: int, first: int, last: int) -> tuple[int, int | None]:
    """Over frames ``first``..``last`` of the ground truth: the frames without ``truth``, and the other
    truth whose box it overlapped most (None when none reached :data:`MET_COVER`)."""
    unseen, best, met = 0, MET_COVER, None
    for f in range(first, last + 1):
        own = [b for b in gts[f] if b.track_id == truth]
        if not own:
            unseen += 1
            continue
        a = np.array(own[0].box, float)
        for b in gts[f]:
            if b.track_id == truth:
                continue
            o = np.array(b.box, float)
            iw = min(a[2], o[2]) - max(a[0], o[0])
            ih = min(a[3], o[3]) - max(a[1], o[1])
            smaller = min((a[2] - a[0]) * (a[3] - a[1]), (o[2] - o[0]) * (o[3] - o[1]))
            cover = max(iw, 0.0) * max(ih, 0.0) / max(smaller, 1e-9)
            if cover >= best:
                best, met = cover, b.track_id
    return unseen, met


def main(argv: list[str] | None = None) -> int:
    """Command line (see the module docstring)."""
    from bench.tracker_replay import _base_settings, load, replay, tracker_config

    p = argparse.ArgumentParser(prog="python -m bench.id_switches", description=__doc__.split("\n\n")[0])
    p.add_argument("recording", help="a file written by bench.tracker_replay record / record-real")
    p.add_argument("--scenarios", help="comma-separated names (default: every one in the recording)")
    p.add_argument("--no-homography", action="store_true", help="replay with every homography dropped")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="tracker setting")
    p.add_argument(
        "--recorded-settings",
        action="store_true",
        help="start from the recording's own tracker settings instead of today's defaults",
    )
    args = p.parse_args(argv)
    try:
        recs = load(args.recording)
        if args.scenarios:
            names = [s.strip() for s in args.scenarios.split(",") if s.strip()]
            if unknown := [n for n in names if n not in recs]:
                raise ValueError(f"{args.recording}: no scenario {unknown}; it holds {list(recs)}")
            recs = {n: recs[n] for n in names}
        cfg = tracker_config(_base_settings(recs, not args.recorded_settings), args.set)
    except (EyeInSkyError, OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    if args.no_homography:
        from bench.tracker_replay import without_motion

        recs = without_motion(recs)
    totals = dict.fromkeys(CAUSES, 0)
    for run in replay(recs, cfg):
        switches = locate(run.gt, run.pred)
        print(f"{run.name}: {len(switches)} ID switch(es)")
        for s in switches:
            totals[s.cause] += 1
            moved = "still reported elsewhere" if s.before_still_reported else "not reported"
            box = ", ".join(f"{v:.0f}" for v in s.truth_box)
            parts = [f"met truth {s.met}"] if s.met is not None else []
            if s.unseen:
                parts.append(f"{s.unseen} frame(s) out of view")
            why = ", ".join(parts) or s.cause
            print(
                f"  frame {s.frame}: truth {s.truth} track {s.before} (last frame {s.before_frame}) -> "
                f"{s.after}; track {s.before} {moved}; truth box ({box}); {why}"
            )
    print("by cause: " + ", ".join(f"{k} {v}" for k, v in totals.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
