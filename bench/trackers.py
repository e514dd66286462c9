"""Our tracker against maintained peer trackers on the same recorded detections and homographies.

Each recording (``python -m bench.tracker_replay record`` / ``record-real``) holds what the pipeline
handed the tracker frame by frame. The same inputs go to our :class:`ByteTracker` and to the peers
installed with the optional ``peers`` extra (``pip install -e .[peers]``, in its own environment:
see docs/TRACKING.md): roboflow ``trackers`` (ByteTrack, OC-SORT, SORT), ``boxmot`` (ByteTrack,
OcSort, BotSort without ReID) and norfair. Peers that take a camera motion get our homographies:
norfair as its ``coord_transformations`` (norfair's own interface), BotSort as its camera-motion
compensation (the affine part, which is all BotSort applies); the others, which take none, can be
fed detections in the first frame's coordinates (``+H``: the product of the homographies maps them
back), the way norfair tracks in absolute coordinates. Peers run at the recording's frame rate with
our config's score thresholds, lost buffer and confirmation count where they have one, their defaults
otherwise (IoU gates, Kalman noise). boxmot ByteTrack has no birth threshold of its own: it starts
tracks at its high threshold (our ``high_thresh``), the others at our ``new_track_thresh``. Each
reports its own boxes: boxmot its Kalman state, roboflow and norfair the detection, ours what
``tracker.output.box`` says (for real-clip recordings the real camera's setting).

    python -m bench.trackers work/rec/rgb.pkl [work/rec/real.pkl ...] [--peers all|none|NAME,...]
        [--per-sequence]

Prints HOTA, AssA, IDF1, IDSW, false IDs and ms/frame per tracker for every recording file and
group (moving camera, static camera, real clips), over the scenarios of that group combined. False
IDs are reported track IDs that never overlap a true object (IoU 0.5) in any frame: a rule that wins
HOTA by putting many short false tracks on the link shows there.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from perception.types import Detection, Homography

Inputs = list[tuple[list[Detection], Homography | None, float, tuple[int, int] | None]]
Output = list[tuple[int, np.ndarray, float]]  # (id, xyxy, score) of the tracks reported this frame


class _Reference:
    """Maps boxes between the current image and the first frame's (the product of the homographies
    so far), for trackers that take no camera motion."""

    def __init__(self) -> None:
        self.m = np.eye(3)  # first frame -> current frame

    def step(self, H: Homography | None) -> None:  # noqa: N803
        if H is not None and H.matrix is not None and np.all(np.isfinite(H.matrix)):
            m = np.asarray(H.matrix, dtype=float) @ self.m
            self.m = m / m[2, 2] if abs(m[2, 2]) > 1e-12 else m

    @staticmethod
    def _map(m: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        b = np.asarray(boxes, dtype=float).reshape(-1, 4)
        corners = np.stack([b[:, [0, 1]], b[:, [2, 1]], b[:, [0, 3]], b[:, [2, 3]]], axis=1)  # (N, 4, 2)
        uvw = corners @ m[:, :2].T + m[:, 2]
        w = np.where(np.abs(uvw[..., 2:3]) < 1e-9, 1e-9, uvw[..., 2:3])
        p = uvw[..., :2] / w
        return np.concatenate([p.min(axis=1), p.max(axis=1)], axis=1)

    def to_ref(self, boxes: np.ndarray) -> np.ndarray:
        return self._map(np.linalg.inv(self.m), boxes)

    def to_current(self, boxes: np.ndarray) -> np.ndarray:
        return self._map(self.m, boxes)


def _dets_array(dets: list[Detection]) -> np.ndarray:
    """(N, 6) x1, y1, x2, y2, score, class 0 of the finite, non-empty boxes."""
    if not dets:
        return np.zeros((0, 6))
    a = np.array([[*d.box, d.score, 0.0] for d in dets], dtype=float)
    ok = np.all(np.isfinite(a), axis=1) & (a[:, 2] > a[:, 0]) & (a[:, 3] > a[:, 1])
    return a[ok]


class Ours:
    """Our ByteTracker with the recording's (or given) config."""

    uses_h = True

    def __init__(self, cfg: Any, fps: float) -> None:
        from perception.tracking import ByteTracker

        self.t = ByteTracker(cfg)

    def update(self, dets, H, ts, size) -> Output:  # noqa: N803
        from bench.common import reportable

        return [(t.track_id, t.box, t.score) for t in self.t.update(dets, H, ts, size) if reportable(t)]


class Roboflow:
    """A roboflow ``trackers`` tracker (ByteTrack, OC-SORT, SORT), optionally in reference coordinates."""

    def __init__(self, name: str, fps: float, with_h: bool, cfg: Any) -> None:
        import trackers

        buffer = max(1, int(round(cfg.max_lost_s * 30)))  # their buffers count 30-fps frames
        if name == "bytetrack":
            self.t = trackers.ByteTrackTracker(
                frame_rate=fps,
                lost_track_buffer=buffer,
                track_activation_threshold=cfg.new_track_thresh,
                minimum_consecutive_frames=cfg.min_hits,
                high_conf_det_threshold=cfg.high_thresh,
            )
        else:
            cls = trackers.OCSORTTracker if name == "ocsort" else trackers.SORTTracker
            self.t = cls(frame_rate=fps, lost_track_buffer=buffer, minimum_consecutive_frames=cfg.min_hits)
        self.ref = _Reference() if with_h else None
        self.uses_h = with_h

    def update(self, dets, H, ts, size) -> Output:  # noqa: N803
        import supervision as sv

        a = _dets_array(dets)
        if self.ref is not None:
            self.ref.step(H)
            a[:, :4] = self.ref.to_ref(a[:, :4]) if len(a) else a[:, :4]
        d = sv.Detections(xyxy=a[:, :4], confidence=a[:, 4], class_id=np.zeros(len(a), dtype=int))
        r = self.t.update(d)
        keep = np.asarray(r.tracker_id) >= 0
        boxes = np.asarray(r.xyxy, dtype=float)[keep]
        if self.ref is not None and len(boxes):
            boxes = self.ref.to_current(boxes)
        conf = r.confidence[keep] if r.confidence is not None else np.ones(len(boxes))
        return [(int(i) + 1, b, float(c)) for i, b, c in zip(r.tracker_id[keep], boxes, conf, strict=True)]


class _GivenCMC:
    """BotSort's camera-motion compensation answering with our homography's affine part."""

    def __init__(self) -> None:
        self.warp = np.eye(2, 3)

    def apply(self, img, dets=None) -> np.ndarray:
        return self.warp

    def reset(self) -> None:
        self.warp = np.eye(2, 3)


class Boxmot:
    """A ``boxmot`` tracker (ByteTrack, OcSort, BotSort without ReID); BotSort+H gets our homography as
    its camera-motion compensation, ByteTrack+H reference coordinates."""

    def __init__(self, name: str, fps: float, with_h: bool, cfg: Any) -> None:
        from boxmot.trackers.box.botsort.tracker import BotSort
        from boxmot.trackers.box.bytetrack.tracker import ByteTrack
        from boxmot.trackers.box.ocsort.tracker import OcSort

        fr = int(round(fps))
        buffer = max(1, int(round(cfg.max_lost_s * 30)))
        if name == "botsort":
            self.t = BotSort(
                use_embeddings=False,
                use_cmc=False,
                frame_rate=fr,
                track_buffer=buffer,
                track_high_thresh=cfg.high_thresh,
                track_low_thresh=cfg.low_thresh,
                new_track_thresh=cfg.new_track_thresh,
            )
            self.cmc = _GivenCMC() if with_h else None
            if self.cmc is not None:
                self.t.cmc = self.cmc
            self.ref = None
        else:
            self.t = (
                ByteTrack(
                    frame_rate=fr, track_buffer=buffer, track_thresh=cfg.high_thresh, min_conf=cfg.low_thresh
                )
                if name == "bytetrack"
                else OcSort(min_hits=cfg.min_hits)
            )
            self.cmc, self.ref = None, (_Reference() if with_h else None)
        self.uses_h = with_h
        self._img: np.ndarray | None = None

    def update(self, dets, H, ts, size) -> Output:  # noqa: N803
        a = _dets_array(dets)
        if self.cmc is not None:
            m = np.eye(3) if H is None or H.matrix is None else np.asarray(H.matrix, dtype=float)
            self.cmc.warp = (
                (m / m[2, 2])[:2] if np.all(np.isfinite(m)) and abs(m[2, 2]) > 1e-12 else np.eye(2, 3)
            )
        if self.ref is not None:
            self.ref.step(H)
            if len(a):
                a[:, :4] = self.ref.to_ref(a[:, :4])
        w, h = size or (640, 512)
        if self._img is None or self._img.shape[:2] != (h, w):
            self._img = np.zeros((h, w, 3), dtype=np.uint8)  # boxmot wants a frame; nothing reads it here
        out = self.t.update(a, self._img)
        if out is None or len(out) == 0:
            return []
        boxes = out[:, :4].astype(float)
        if self.ref is not None:
            boxes = self.ref.to_current(boxes)
        return [(int(r[4]), b, float(r[5])) for r, b in zip(out, boxes, strict=True)]


class _NorfairMotion:
    """Our homographies as norfair's ``CoordinatesTransformation`` (absolute = the first frame)."""

    def __init__(self, m: np.ndarray) -> None:
        self.m, self.inv = m, np.linalg.inv(m)

    @staticmethod
    def _apply(m: np.ndarray, points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        uvw = p @ m[:, :2].T + m[:, 2]
        w = np.where(np.abs(uvw[:, 2:3]) < 1e-9, 1e-9, uvw[:, 2:3])
        return uvw[:, :2] / w

    def abs_to_rel(self, points: np.ndarray) -> np.ndarray:
        return self._apply(self.m, points)

    def rel_to_abs(self, points: np.ndarray) -> np.ndarray:
        return self._apply(self.inv, points)


class Norfair:
    """norfair with IoU distance; +H: our homographies as its coordinate transformation."""

    def __init__(self, name: str, fps: float, with_h: bool, cfg: Any) -> None:
        import norfair

        self.nf = norfair
        self.t = norfair.Tracker(distance_function="iou", distance_threshold=0.9, initialization_delay=1)
        self.ref = _Reference() if with_h else None
        self.uses_h = with_h
        self.frame = 0

    def update(self, dets, H, ts, size) -> Output:  # noqa: N803
        a = _dets_array(dets)
        self.frame += 1
        nd = [
            self.nf.Detection(points=r[:4].reshape(2, 2), scores=np.array([r[4], r[4]]), data=(self.frame, k))
            for k, r in enumerate(a)
        ]
        motion = None
        if self.ref is not None:
            self.ref.step(H)
            motion = _NorfairMotion(self.ref.m)
        objs = self.t.update(nd, coord_transformations=motion) if motion else self.t.update(nd)
        out = []
        for o in objs:
            frame, k = o.last_detection.data
            if frame == self.frame:  # matched this frame: report its detection, as ours does
                out.append((int(o.id), a[k, :4], float(a[k, 4])))
        return out


PEERS: dict[str, Callable[[float, Any], Any]] = {
    "trackers ByteTrack": lambda fps, cfg: Roboflow("bytetrack", fps, False, cfg),
    "trackers ByteTrack+H": lambda fps, cfg: Roboflow("bytetrack", fps, True, cfg),
    "trackers OC-SORT": lambda fps, cfg: Roboflow("ocsort", fps, False, cfg),
    "trackers SORT": lambda fps, cfg: Roboflow("sort", fps, False, cfg),
    "boxmot ByteTrack": lambda fps, cfg: Boxmot("bytetrack", fps, False, cfg),
    "boxmot ByteTrack+H": lambda fps, cfg: Boxmot("bytetrack", fps, True, cfg),
    "boxmot OcSort": lambda fps, cfg: Boxmot("ocsort", fps, False, cfg),
    "boxmot BotSort": lambda fps, cfg: Boxmot("botsort", fps, False, cfg),
    "boxmot BotSort+H": lambda fps, cfg: Boxmot("botsort", fps, True, cfg),
    "norfair": lambda fps, cfg: Norfair("iou", fps, False, cfg),
    "norfair+H": lambda fps, cfg: Norfair("iou", fps, True, cfg),
}


def group_of(rec) -> str:
    """``real IR`` / ``real RGB``, ``moving`` (the camera turns or pans) or ``static``, from the
    recording's metadata."""
    if rec.meta.get("modality") == "real":
        sensor = rec.meta.get("sensor", "")
        return f"real {sensor}".strip()
    meta = getattr(rec.gt, "meta", {}) or {}
    desc = str(meta.get("description", "")).lower()
    moving = meta.get("camera") == "Moving" or desc.startswith("replay") or "panning" in desc
    return "moving" if moving else "static"


def run_tracker(
    make: Callable[[float, Any], Any], recs: dict, cfg: Any, fps: float
) -> tuple[list, float, int]:
    """Every recording through one tracker: SimRun list, seconds spent in update, frames."""
    from bench.common import SimRun
    from evaluation import EvalBox, Sequence

    runs, spent, frames = [], 0.0, 0
    for name, r in recs.items():
        tracker = make(fps, cfg)
        boxes = []
        for f, (dets, H, ts, size) in enumerate(r.inputs):  # noqa: N806
            t0 = time.perf_counter()
            out = tracker.update(dets, H if tracker.uses_h else None, ts, size)
            spent += time.perf_counter() - t0
            boxes += [
                EvalBox(frame=f, track_id=i, box=tuple(float(v) for v in b), score=s) for i, b, s in out
            ]
        frames += len(r.inputs)
        runs.append(
            SimRun(
                name=name, gt=r.gt, pred=Sequence(name, boxes, num_frames=r.pred.num_frames), detections=None
            )
        )
    return runs, spent, frames


FALSE_ID_IOU = 0.5  # a reported ID overlapping no true object this much in any frame is a false one


def false_ids(gt, pred) -> int:
    """Track IDs of ``pred`` (an ``evaluation.Sequence``) that never overlap a ``gt`` object at IoU
    ``FALSE_ID_IOU`` in any frame they are reported in: what a link would have announced for nothing."""
    from evaluation.matching import iou_matrix

    truth: dict[int, list] = {}
    for b in gt.boxes:
        truth.setdefault(b.frame, []).append(b.box)
    by_frame: dict[int, list] = {}
    for b in pred.boxes:
        by_frame.setdefault(b.frame, []).append(b)
    real: set[int] = set()
    for f, boxes in by_frame.items():
        if f not in truth:
            continue
        hit = iou_matrix(np.array([b.box for b in boxes]), np.array(truth[f])) >= FALSE_ID_IOU
        real |= {b.track_id for b, h in zip(boxes, hit.any(axis=1).tolist(), strict=True) if h}
    return len({b.track_id for b in pred.boxes} - real)


def compare(
    recs: dict, cfg: Any, peers: list[str], fps: float, per_sequence: dict | None = None
) -> list[list[Any]]:
    """Rows (tracker, HOTA, AssA, IDF1, IDSW, false IDs, ms/frame) over ``recs`` combined;
    ``per_sequence``, when given, is filled with ``{tracker: {sequence: (metrics, false IDs)}}``."""
    from bench.accuracy import tracking_report

    rows = []
    for name in ["ours", *peers]:
        make = (lambda f, c: Ours(c, f)) if name == "ours" else PEERS[name]
        runs, spent, frames = run_tracker(make, recs, cfg, fps)
        rep = tracking_report(runs)
        m = rep.overall
        false = {r.name: false_ids(r.gt, r.pred) for r in runs}
        ms = 1000 * spent / max(frames, 1)
        rows.append([name, 100 * m.hota, 100 * m.assa, 100 * m.idf1, m.idsw, sum(false.values()), ms])
        if per_sequence is not None:
            per_sequence[name] = {s: (v, false[s]) for s, v in rep.per_sequence.items()}
    return rows


def _per_sequence_table(per: dict) -> str:
    """Sequences as rows, trackers as columns: HOTA / AssA / IDSW / false IDs of each."""
    names = list(per)
    seqs = list(next(iter(per.values())))

    def cell(m, false: int) -> str:
        return f"{100 * m.hota:.1f} / {100 * m.assa:.1f} / {m.idsw} / {false}"

    head = "| sequence | " + " | ".join(names) + " |\n|---|" + "---|" * len(names) + "\n"
    rows = [f"| {s} | " + " | ".join(cell(*per[n][s]) for n in names) + " |" for s in seqs]
    return head + "\n".join(rows)


def _table(rows: list[list[Any]]) -> str:
    head = "| tracker | HOTA | AssA | IDF1 | IDSW | false IDs | ms/frame |\n|---|---|---|---|---|---|---|\n"
    return head + "\n".join(
        f"| {r[0]} | {r[1]:.2f} | {r[2]:.2f} | {r[3]:.2f} | {r[4]} | {r[5]} | {r[6]:.3f} |" for r in rows
    )


def available_peers() -> list[str]:
    """Peers whose package imports here."""
    import importlib.util

    need = {"trackers": "trackers", "boxmot": "boxmot", "norfair": "norfair"}
    have = {k for k, mod in need.items() if importlib.util.find_spec(mod) is not None}
    return [p for p in PEERS if p.split()[0].split("+")[0] in have]


def main(argv: list[str] | None = None) -> int:
    """Command line (see the module docstring)."""
    from bench.tracker_replay import _base_settings, load, tracker_config

    p = argparse.ArgumentParser(prog="python -m bench.trackers", description=__doc__.split("\n\n")[0])
    p.add_argument("recordings", nargs="+", help="files written by bench.tracker_replay record / record-real")
    p.add_argument("--peers", default="all", help="all (those installed), none, or comma-separated names")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="our tracker's settings")
    p.add_argument("--defaults", action="store_true", help="(the default) our tracker at today's defaults")
    p.add_argument(
        "--recorded-settings", action="store_true", help="our tracker with the settings it was recorded with"
    )
    p.add_argument(
        "--per-sequence",
        action="store_true",
        help="also a table per sequence (HOTA / AssA / IDSW per tracker)",
    )
    args = p.parse_args(argv)
    if args.peers == "all":
        peers = available_peers()
    elif args.peers == "none":
        peers = []
    else:
        peers = [s.strip() for s in args.peers.split(",")]
        unknown = [s for s in peers if s not in PEERS]
        if unknown:
            print(f"error: unknown peer(s) {unknown}; known: {list(PEERS)}", file=sys.stderr)
            return 1
    if not peers:
        print(
            "(no peer trackers installed: pip install -e .[peers] in their own environment)", file=sys.stderr
        )
    try:
        for path in args.recordings:
            recs = load(Path(path))
            first = next(iter(recs.values()))
            cfg = tracker_config(_base_settings(recs, not args.recorded_settings), args.set)
            fps = float(first.meta.get("fps") or 30.0)
            if first.meta.get("modality") == "real":
                fps = 30.0
            groups: dict[str, dict] = {}
            for name, r in recs.items():
                groups.setdefault(group_of(r), {})[name] = r
            for g, sub in sorted(groups.items()):
                print(f"\n### {Path(path).name}: {g} ({len(sub)} sequences, {fps:g} fps)\n")
                per: dict | None = {} if args.per_sequence else None
                print(_table(compare(sub, cfg, peers, fps, per)), flush=True)
                if per:
                    print(
                        "\nHOTA / AssA / IDSW / false IDs per sequence:\n\n" + _per_sequence_table(per),
                        flush=True,
                    )
    except (OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    from bench.trackers import main as _main

    raise SystemExit(_main())
