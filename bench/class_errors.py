"""The wrong tracks of a classifier replay, one by one: what a track was, what it ended as, and why.

For each track whose final label differs from its true class (``bench.class_range``): the scenario,
the track, the true class, the label, the median box size (longer side, px) while paired, how many
frames it paired, the share of its crops each class wins on its own (no vote), and a reason:

- ``re-found on another target``: the ID paired with more than one target (the tracker handed it
  over after a gap), and the label is the other target's class or was decided before the hand-over;
- ``crops read <class>``: most of the track's own crops read the wrong class (the encoder);
- ``vote``: most crops read the true class, the vote or lock ended elsewhere.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from dataclasses import dataclass
from typing import Any

import numpy as np

from bench.class_range import pairs, track_classes


@dataclass
class WrongTrack:
    """One track whose final label is not its true class."""

    camera: str
    scenario: str
    track_id: int
    true: str
    label: str
    size_px: float
    frames: int
    targets: int
    crop_shares: dict[str, float]
    why: str

    def line(self) -> str:
        shares = ", ".join(f"{c} {v:.2f}" for c, v in sorted(self.crop_shares.items(), key=lambda kv: -kv[1]))
        return (
            f"{self.camera} {self.scenario} id {self.track_id}: {self.true} -> {self.label}, "
            f"{self.size_px:.0f} px, {self.frames} frames, {self.targets} target(s); crops {shares or '-'}; "
            f"{self.why}"
        )


def crop_table(recs: list) -> list[dict[str, Any]]:
    """Every recorded crop with the ground-truth class of the target its box pairs with (IoU 0.5)."""
    rows = []
    for rec in recs:
        matched = {(p.frame, p.track_id): g for g, p in pairs(rec.gt, rec.pred)}
        for fr in rec.frames:
            for t in fr.tracks:
                key = (fr.seq, t.track_id)
                if key not in rec.crops:
                    continue
                g = matched.get(key)
                x1, y1, x2, y2 = (float(v) for v in t.box)
                rows.append(
                    {
                        "scenario": rec.name,
                        "seq": fr.seq,
                        "track_id": t.track_id,
                        "true": None if g is None else g.label,
                        "size_px": max(x2 - x1, y2 - y1),
                        "key": key,
                    }
                )
    return rows


def wrong_tracks(camera: str, recs, runs, encoder, classifier) -> list[WrongTrack]:
    """The wrong tracks of replayed ``runs`` of ``recs`` (the recording's scenarios, in order)."""
    out = []
    for rec, run in zip(recs, runs, strict=True):
        matched = pairs(run.gt, run.pred)
        per_track: dict[int, list] = defaultdict(list)
        for g, p in matched:
            per_track[p.track_id].append((g, p))
        for tid, (true, label) in sorted(track_classes(run, matched).items()):
            if true == label:
                continue
            ps = per_track[tid]
            sizes = [max(p.box[2] - p.box[0], p.box[3] - p.box[1]) for _, p in ps]
            targets = Counter(g.track_id for g, _ in ps)
            keys = sorted(k for k in rec.crops if k[1] == tid)
            shares: dict[str, float] = {}
            if keys:
                res = classifier.classify(encoder.embed([rec.crops[k] for k in keys]))
                n = Counter(r.label for r in res)
                shares = {c: v / len(res) for c, v in n.items()}
            top = max(shares, key=shares.__getitem__) if shares else None
            if len(targets) > 1 and targets.most_common(2)[1][1] >= 0.1 * len(ps):
                why = "re-found on another target"
            elif top is not None and top != true:
                why = f"crops read {top}"
            else:
                why = "vote"
            out.append(
                WrongTrack(
                    camera,
                    rec.name,
                    tid,
                    true,
                    label,
                    float(np.median(sizes)) if sizes else 0.0,
                    len(ps),
                    len(targets),
                    shares,
                    why,
                )
            )
    return out


SIZE_BINS = ((0, 8), (8, 16), (16, 32), (32, 1e9))


def crop_report(recs, encoder, classifier) -> dict:
    """Per crop, no vote: the recorded crops whose box pairs with a target, classified one by one.
    Returns ``{"macro_f1", "recall": {class: (right, crops)}, "by_size": {(class, bin): (right, crops)}}``
    (bins of the box's longer side, px: :data:`SIZE_BINS`)."""
    from perception.types import CLASS_NAMES

    rows = [r for r in crop_table(recs) if r["true"] is not None]
    byname = {r.name: r for r in recs}
    if not rows:
        return {"macro_f1": None, "recall": {}, "by_size": {}}
    res = []
    for i in range(0, len(rows), 256):
        chunk = rows[i : i + 256]
        res += classifier.classify(encoder.embed([byname[r["scenario"]].crops[r["key"]] for r in chunk]))
    true = [r["true"] for r in rows]
    pred = [c.label for c in res]
    f1 = []
    recall, by_size = {}, {}
    for c in CLASS_NAMES:
        tp = sum(t == c and p == c for t, p in zip(true, pred, strict=True))
        n_t = sum(t == c for t in true)
        n_p = sum(p == c for p in pred)
        if n_t or n_p:
            f1.append(2 * tp / (n_t + n_p))
        if n_t:
            recall[c] = (tp, n_t)
        for lo, hi in SIZE_BINS:
            sel = [
                p == c for r, t, p in zip(rows, true, pred, strict=True) if t == c and lo <= r["size_px"] < hi
            ]
            if sel:
                by_size[(c, f"{lo:g}-{hi:g}" if hi < 1e9 else f">{lo:g}")] = (sum(sel), len(sel))
    return {"macro_f1": float(np.mean(f1)), "recall": recall, "by_size": by_size}


def crop_line(rep: dict) -> str:
    """One line of :func:`crop_report`: per-crop macro-F1, recall per class and size bin."""
    if rep["macro_f1"] is None:
        return "no paired crops"
    parts = [f"{c} {k}/{n}" for c, (k, n) in rep["recall"].items()]
    sizes = [f"{c} {b} {k}/{n}" for (c, b), (k, n) in rep["by_size"].items()]
    return f"per-crop macro-F1 {rep['macro_f1']:.3f}; " + ", ".join(parts) + "\n    " + ", ".join(sizes)
