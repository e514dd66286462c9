"""Read and write the evaluation's inputs: MOTChallenge txt, ``tracks.jsonl`` and MOT folder layouts.

Every malformed input raises :class:`app.errors.InputError` with one line naming the file and,
where it applies, the line number.
"""

from __future__ import annotations

import configparser
import json
import logging
import math
from dataclasses import replace
from pathlib import Path
from typing import Any, Literal

from common.errors import InputError
from evaluation.sequences import EvalBox, Sequence
from perception.types import CLASS_NAMES

log = logging.getLogger(__name__)

# Track states of tracks.jsonl that count as reported output (tentative tracks are not reported).
DEFAULT_JSONL_STATES = frozenset({"confirmed"})

# Longest sequence we accept (~4 days at 30 fps). The metrics build per-frame structures up to the
# last frame (or seqLength), so one typo'd frame number like 99999999999 would otherwise allocate
# until the machine runs out of memory instead of failing fast.
MAX_FRAMES = 10_000_000

# Track ids must fit a signed 64-bit int: the metrics hold them in numpy integer arrays.
MAX_ABS_ID = 2**63 - 1


def _reported(track: dict, states: frozenset[str] | None) -> bool:
    """Same rule as ``app/sinks/files_sink.py: reportable`` (what mot.txt holds), on the JSON view.

    A track counts when its state is one of ``states`` and it was updated in this frame
    (``time_since_update == 0``); fields a file lacks do not exclude the track.
    """
    if states is None:
        return True
    if track.get("state") is not None and track["state"] not in states:
        return False
    return not track.get("time_since_update")


def class_name_of_id(class_id: int) -> str | None:
    """MOT class id (1-based index into ``CLASS_NAMES``) to a name; None when it is not one of ours."""
    return CLASS_NAMES[class_id - 1] if 1 <= class_id <= len(CLASS_NAMES) else None


def class_id_of_name(name: str | None) -> int:
    """Inverse of :func:`class_name_of_id`; -1 for None / unknown labels."""
    return CLASS_NAMES.index(name) + 1 if name in CLASS_NAMES else -1


def _floats(parts: list[str], path: Path, lineno: int, line: str) -> list[float]:
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise InputError(f"{path}:{lineno}: malformed line (non-numeric field): {line!r}") from None
    if not all(math.isfinite(v) for v in vals):
        raise InputError(f"{path}:{lineno}: malformed line (non-finite value): {line!r}")
    return vals


def _check_box(path: Path, lineno: int, line: str, frame: float, w: float, h: float) -> None:
    if frame < 1 or frame != int(frame):
        raise InputError(f"{path}:{lineno}: frame must be an integer >= 1 (MOT frames are 1-based): {line!r}")
    if frame > MAX_FRAMES:
        raise InputError(f"{path}:{lineno}: frame {frame:g} is above the limit of {MAX_FRAMES}: {line!r}")
    if w < 0 or h < 0:
        raise InputError(f"{path}:{lineno}: negative box width/height: {line!r}")


def _check_id(tid: float, path: Path, lineno: int, line: str) -> None:
    """Refuse ids numpy cannot hold (e.g. ``1e300``), which would crash the metrics with OverflowError,
    and fractional ones, which would silently merge two tracks (1.5 and 1.2 both into track 1)."""
    if abs(tid) > MAX_ABS_ID:
        raise InputError(f"{path}:{lineno}: id {tid:g} is outside the signed 64-bit range: {line!r}")
    if tid != int(tid):
        raise InputError(f"{path}:{lineno}: id {tid:g} is not an integer: {line!r}")


def _lines(path: Path):
    if not path.is_file():
        raise InputError(f"{path}: file not found")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read ({exc})") from None
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if line and not line.startswith("#"):
            yield lineno, line


def _check_unique(seen: dict[tuple[int, int], int], key: tuple[int, int], path: Path, lineno: int) -> None:
    if key in seen:
        raise InputError(
            f"{path}:{lineno}: id {key[1]} appears twice in frame {key[0] + 1} (first at line {seen[key]})"
        )
    seen[key] = lineno


def read_mot_gt(path: str | Path, name: str | None = None) -> Sequence:
    """Read MOTChallenge ground truth ``frame,id,x,y,w,h,conf,class_id,visibility``.

    Rows with ``conf == 0`` are "ignore" rows in MOTChallenge and are dropped. ``seqinfo.ini``
    beside the ``gt/`` folder (if present) gives the sequence length and name; a ``gt.json``
    sidecar there gives scenario descriptors and per-object distances (see :func:`_object_entries`).
    """
    path = Path(path)
    boxes: list[EvalBox] = []
    seen: dict[tuple[int, int], int] = {}
    for lineno, line in _lines(path):
        parts = [p.strip() for p in line.split(",")]
        if len(parts) < 6:
            raise InputError(
                f"{path}:{lineno}: malformed gt line (need >= 6 fields, got {len(parts)}): {line!r}"
            )
        v = _floats(parts[:9], path, lineno, line)
        frame, tid, x, y, w, h = v[:6]
        _check_box(path, lineno, line, frame, w, h)
        _check_id(tid, path, lineno, line)
        conf = v[6] if len(v) > 6 else 1.0
        class_id = int(v[7]) if len(v) > 7 else -1
        vis = v[8] if len(v) > 8 else 1.0
        if conf == 0:
            continue
        key = (int(frame) - 1, int(tid))
        _check_unique(seen, key, path, lineno)
        boxes.append(
            EvalBox(
                frame=key[0],
                track_id=key[1],
                box=(x, y, x + w, y + h),
                score=1.0,
                label=class_name_of_id(class_id),
                visibility=vis,
            )
        )
    seq_dir = path.parent.parent if path.parent.name == "gt" else path.parent
    info = read_seqinfo(seq_dir / "seqinfo.ini")
    meta = read_sidecar_meta(seq_dir / "gt.json")
    distances = read_sidecar_distances(seq_dir / "gt.json")
    if distances:
        boxes = [replace(b, distance_m=distances.get((b.frame, b.track_id), b.distance_m)) for b in boxes]
    seq_name = name or info.get("name") or (seq_dir.name if path.parent.name == "gt" else path.stem)
    length = info.get("seqLength")
    return Sequence(
        name=seq_name, boxes=boxes, num_frames=int(length) if length else None, meta=meta, source=str(path)
    )


def read_mot_pred(path: str | Path, name: str | None = None, unique_ids: bool = True) -> Sequence:
    """Read MOTChallenge predictions ``frame,id,x,y,w,h,score,-1,-1,-1[,class_name]``.

    Args:
        path: the txt file.
        name: sequence name (default: the file stem).
        unique_ids: reject an id repeated within a frame (tracks); detections with id -1 are exempt.
    """
    path = Path(path)
    boxes: list[EvalBox] = []
    seen: dict[tuple[int, int], int] = {}
    for lineno, line in _lines(path):
        parts = [p.strip() for p in line.split(",")]
        if len(parts) < 6:
            raise InputError(
                f"{path}:{lineno}: malformed prediction line (need >= 6 fields, got {len(parts)}): {line!r}"
            )
        v = _floats(parts[: min(len(parts), 10)], path, lineno, line)
        frame, tid, x, y, w, h = v[:6]
        _check_box(path, lineno, line, frame, w, h)
        _check_id(tid, path, lineno, line)
        score = v[6] if len(v) > 6 else 1.0
        label = parts[10].lower() if len(parts) > 10 and parts[10] else None
        key = (int(frame) - 1, int(tid))
        if unique_ids and key[1] >= 0:
            _check_unique(seen, key, path, lineno)
        boxes.append(
            EvalBox(frame=key[0], track_id=key[1], box=(x, y, x + w, y + h), score=score, label=label)
        )
    return Sequence(name=name or path.stem, boxes=boxes, source=str(path))


def _is_int(v: Any) -> bool:
    # JSON true/false load as bool, a subclass of int: not a frame number or an id.
    return isinstance(v, int) and not isinstance(v, bool)


def _jsonl_score(item: dict, path: Path, lineno: int, what: str) -> float:
    """``score`` of a jsonl track/detection: 1.0 when absent, else a finite number (no NaN, as in MOT)."""
    score = item.get("score")
    if score is None:
        return 1.0
    if not isinstance(score, int | float) or isinstance(score, bool) or not math.isfinite(score):
        raise InputError(f"{path}:{lineno}: {what} 'score' must be a finite number, got {score!r}")
    return float(score)


def _jsonl_str(item: dict, key: str, path: Path, lineno: int, what: str) -> str | None:
    """Optional string field (``state``, ``label``); anything else would be unhashable or a junk label."""
    v = item.get(key)
    if v is not None and not isinstance(v, str):
        raise InputError(f"{path}:{lineno}: {what} {key!r} must be a string, got {v!r}")
    return v


def _jsonl_box(item: Any, path: Path, lineno: int, what: str) -> tuple[float, float, float, float]:
    box = item.get("box") if isinstance(item, dict) else None
    if not isinstance(box, list) or len(box) != 4:
        raise InputError(f"{path}:{lineno}: {what} without a 4-number 'box'")
    try:
        x1, y1, x2, y2 = (float(b) for b in box)
    except (TypeError, ValueError):
        raise InputError(f"{path}:{lineno}: {what} 'box' is not numeric: {box!r}") from None
    if not all(math.isfinite(b) for b in (x1, y1, x2, y2)) or x2 < x1 or y2 < y1:
        raise InputError(f"{path}:{lineno}: {what} 'box' is not a finite xyxy box: {box!r}")
    return x1, y1, x2, y2


def read_tracks_jsonl(
    path: str | Path,
    name: str | None = None,
    kind: Literal["tracks", "detections"] = "tracks",
    states: frozenset[str] | None = DEFAULT_JSONL_STATES,
) -> Sequence:
    """Read the pipeline's ``tracks.jsonl`` (``perception/serialize.py: frame_result_to_dict``).

    Args:
        path: the jsonl file; its ``"frame"`` is the 0-based frame index.
        name: sequence name (default: the parent folder's name).
        kind: ``"tracks"`` reads the ``tracks`` list; ``"detections"`` the raw ``detections`` list
            (falls back to tracks when a file has no detections).
        states: track states to keep, together with ``time_since_update == 0`` (the rule of
            ``mot.txt``); ``None`` keeps every track.
    """
    path = Path(path)
    boxes: list[EvalBox] = []
    seen: dict[tuple[int, int], int] = {}
    any_dets = False
    rows: list[tuple[int, dict]] = []
    for lineno, line in _lines(path):
        try:
            row = json.loads(line)
        except json.JSONDecodeError as exc:
            raise InputError(f"{path}:{lineno}: invalid JSON ({exc.msg})") from None
        if not isinstance(row, dict) or not _is_int(row.get("frame")) or row["frame"] < 0:
            raise InputError(f"{path}:{lineno}: line needs an integer 'frame' >= 0")
        if row["frame"] >= MAX_FRAMES:  # 0-based here, so the same limit as MOT's 1-based frames
            raise InputError(f"{path}:{lineno}: frame {row['frame']} is above the limit of {MAX_FRAMES}")
        if not isinstance(row.get("tracks", []), list) or not isinstance(row.get("detections", []), list):
            raise InputError(f"{path}:{lineno}: 'tracks'/'detections' must be lists")
        any_dets = any_dets or "detections" in row
        rows.append((lineno, row))
    use_dets = kind == "detections" and any_dets
    if kind == "detections" and not any_dets:
        log.info("%s: no 'detections' in the file, scoring its tracks as detections", path)
    for lineno, row in rows:
        frame = row["frame"]
        if use_dets:
            for k, d in enumerate(row.get("detections", [])):
                box = _jsonl_box(d, path, lineno, "detection")
                cid = d.get("class_id")
                label = CLASS_NAMES[cid] if isinstance(cid, int) and 0 <= cid < len(CLASS_NAMES) else None
                score = _jsonl_score(d, path, lineno, "detection")
                boxes.append(EvalBox(frame=frame, track_id=k, box=box, score=score, label=label))
            continue
        for t in row.get("tracks", []):
            box = _jsonl_box(t, path, lineno, "track")
            # Type-check before _reported, which hashes 'state' (a list there is a TypeError).
            _jsonl_str(t, "state", path, lineno, "track")
            if not _reported(t, states):
                continue
            tid = t.get("id")
            if not _is_int(tid):
                raise InputError(f"{path}:{lineno}: track without an integer 'id'")
            if abs(tid) > MAX_ABS_ID:
                raise InputError(f"{path}:{lineno}: track 'id' {tid} is outside the signed 64-bit range")
            _check_unique(seen, (frame, tid), path, lineno)
            score = _jsonl_score(t, path, lineno, "track")
            label = _jsonl_str(t, "label", path, lineno, "track")
            boxes.append(
                EvalBox(
                    frame=frame,
                    track_id=tid,
                    box=box,
                    score=score,
                    label=label.lower() if label is not None else None,
                )
            )
    return Sequence(name=name or path.parent.name, boxes=boxes, source=str(path))


def read_predictions(path: str | Path, name: str | None = None, detections: bool = False) -> Sequence:
    """Read a prediction file by its suffix: ``.jsonl`` (tracks.jsonl) or MOT ``.txt``."""
    path = Path(path)
    if path.suffix == ".jsonl":
        return read_tracks_jsonl(path, name=name, kind="detections" if detections else "tracks")
    return read_mot_pred(path, name=name, unique_ids=not detections)


def read_seqinfo(path: Path) -> dict[str, Any]:
    """``[Sequence]`` section of a MOTChallenge ``seqinfo.ini``; {} when the file is absent."""
    if not path.is_file():
        return {}
    cp = configparser.ConfigParser()
    cp.optionxform = str  # keep MOT's camelCase keys
    try:
        cp.read(path)
    except configparser.Error as exc:
        raise InputError(f"{path}: malformed seqinfo.ini ({str(exc).splitlines()[0]})") from None
    if "Sequence" not in cp:
        raise InputError(f"{path}: seqinfo.ini has no [Sequence] section")
    sec = dict(cp["Sequence"])
    if "seqLength" in sec:
        try:
            sec["seqLength"] = int(sec["seqLength"])
        except ValueError:
            raise InputError(f"{path}: seqLength is not an integer ({sec['seqLength']!r})") from None
        # num_frames comes from here and sizes every per-frame structure of the metrics.
        if not 0 <= sec["seqLength"] <= MAX_FRAMES:
            raise InputError(f"{path}: seqLength must be 0..{MAX_FRAMES}, got {sec['seqLength']}")
    return sec


def _load_sidecar(path: Path) -> dict[str, Any]:
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise InputError(f"{path}: invalid JSON sidecar ({exc})") from None
    return data if isinstance(data, dict) else {}


def read_sidecar_meta(path: Path) -> dict[str, Any]:
    """Scalar scenario descriptors from a ``gt.json`` sidecar (its ``scenario``/``meta`` mapping)."""
    data = _load_sidecar(path)
    src = data.get("scenario") if isinstance(data.get("scenario"), dict) else data.get("meta", data)
    if not isinstance(src, dict):
        return {}
    return {k: v for k, v in src.items() if isinstance(v, str | int | float | bool)}


def _object_entries(data: dict[str, Any]):
    """``(frame, id, distance_m)`` of a sidecar's per-object records, in either layout it may use.

    Flat: ``"objects": [{"frame", "id"|"track_id", "distance_m"}, ...]``; nested:
    ``"frames": [{"frame"|"index", "objects"|"gt": [{"id"|"track_id", "distance_m"}, ...]}, ...]``.
    Frames are 0-based like the simulator's frame index.
    """

    def ident(o: dict) -> Any:
        return o.get("id", o.get("track_id"))

    for o in data.get("objects", []) if isinstance(data.get("objects"), list) else []:
        if isinstance(o, dict):
            yield o.get("frame"), ident(o), o.get("distance_m")
    for k, fr in enumerate(data.get("frames", []) if isinstance(data.get("frames"), list) else []):
        if not isinstance(fr, dict):
            continue
        idx = fr.get("frame", fr.get("index", k))
        for o in fr.get("objects", fr.get("gt", [])) or []:
            if isinstance(o, dict):
                yield idx, ident(o), o.get("distance_m")


def read_sidecar_distances(path: Path) -> dict[tuple[int, int], float]:
    """Per-object distances ``{(frame, id): metres}`` from a ``gt.json`` sidecar ({} when it has none)."""
    out = {}
    for frame, tid, dist in _object_entries(_load_sidecar(path)):
        if (
            isinstance(frame, int)
            and isinstance(tid, int)
            and isinstance(dist, int | float)
            and math.isfinite(dist)
        ):
            out[(frame, tid)] = float(dist)
    return out


def write_seqinfo(
    path: Path, name: str, length: int, width: int = 0, height: int = 0, fps: float = 30.0
) -> None:
    """Write a MOTChallenge ``seqinfo.ini``."""
    path.write_text(
        "[Sequence]\n"
        f"name={name}\nimDir=img1\nframeRate={fps:g}\nseqLength={length}\n"
        f"imWidth={width}\nimHeight={height}\nimExt=.jpg\n"
    )


def write_mot_gt(
    seq: Sequence, seq_dir: str | Path, width: int = 0, height: int = 0, fps: float = 30.0
) -> Path:
    """Write ``seq_dir/gt/gt.txt`` and ``seq_dir/seqinfo.ini``; returns the gt.txt path."""
    seq_dir = Path(seq_dir)
    (seq_dir / "gt").mkdir(parents=True, exist_ok=True)
    rows = sorted(seq.boxes, key=lambda b: (b.frame, b.track_id))
    lines = [
        f"{b.frame + 1},{b.track_id},{b.box[0]:.3f},{b.box[1]:.3f},{b.box[2] - b.box[0]:.3f},"
        f"{b.box[3] - b.box[1]:.3f},1,{class_id_of_name(b.label)},{b.visibility:g}"
        for b in rows
    ]
    gt_path = seq_dir / "gt" / "gt.txt"
    gt_path.write_text("\n".join(lines) + ("\n" if lines else ""))
    write_seqinfo(seq_dir / "seqinfo.ini", seq.name, seq.frame_count(), width, height, fps)
    return gt_path


def write_mot_pred(seq: Sequence, path: str | Path, with_labels: bool = True) -> Path:
    """Write predictions as MOT txt ``frame,id,x,y,w,h,score,-1,-1,-1[,class_name]``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = sorted(seq.boxes, key=lambda b: (b.frame, b.track_id))
    lines = []
    for b in rows:
        line = (
            f"{b.frame + 1},{b.track_id},{b.box[0]:.3f},{b.box[1]:.3f},{b.box[2] - b.box[0]:.3f},"
            f"{b.box[3] - b.box[1]:.3f},{b.score:.4f},-1,-1,-1"
        )
        if with_labels and b.label is not None:
            line += f",{b.label}"
        lines.append(line)
    path.write_text("\n".join(lines) + ("\n" if lines else ""))
    return path


def _gt_dir_sequences(gt_dir: Path) -> dict[str, Path]:
    found = {p.parent.parent.name: p for p in sorted(gt_dir.glob("*/gt/gt.txt"))}
    if not found:
        raise InputError(f"{gt_dir}: no <name>/gt/gt.txt sequences found")
    return found


def _pred_file_for(pred_dir: Path, name: str) -> Path | None:
    for cand in (
        pred_dir / f"{name}.txt",
        pred_dir / f"{name}.jsonl",
        pred_dir / name / "tracks.jsonl",
        pred_dir / name / "mot.txt",
        pred_dir / name / "tracks.txt",
    ):
        if cand.is_file():
            return cand
    return None


def load_pairs(
    gt: str | Path, pred: str | Path, detections: bool = False, allow_missing: bool = False
) -> tuple[dict[str, Sequence], dict[str, Sequence]]:
    """Load ground truth and predictions, a single file each or folders matched by sequence name.

    Folder layouts: ground truth ``GT/<name>/gt/gt.txt`` (docs/INTERFACES.md); predictions
    ``PRED/<name>.txt``, ``PRED/<name>.jsonl``, ``PRED/<name>/tracks.jsonl`` or ``PRED/<name>/mot.txt``
    (an ``eyeinsky run`` output folder per sequence), first found wins.

    Args:
        gt: ground-truth file or folder.
        pred: prediction file or folder.
        detections: read predictions as detections (jsonl ``detections`` list; ids need not be unique).
        allow_missing: score a ground-truth sequence without predictions as empty output instead of
            raising :class:`InputError`.
    """
    gt, pred = Path(gt), Path(pred)
    if not gt.exists():
        raise InputError(f"{gt}: ground truth not found")
    if not pred.exists():
        raise InputError(f"{pred}: predictions not found")
    if gt.is_file():
        g = read_mot_gt(gt)
        if pred.is_dir():
            p_path = _pred_file_for(pred, g.name)
            if p_path is None:
                raise InputError(f"{pred}: no predictions for sequence {g.name!r}")
        else:
            p_path = pred
        return {g.name: g}, {g.name: read_predictions(p_path, name=g.name, detections=detections)}
    if not pred.is_dir():
        raise InputError(f"{pred}: ground truth is a folder, so predictions must be a folder too")
    gts, preds = {}, {}
    missing = []
    for name, gpath in _gt_dir_sequences(gt).items():
        gts[name] = read_mot_gt(gpath, name=name)
        p_path = _pred_file_for(pred, name)
        if p_path is None:
            missing.append(name)
            preds[name] = Sequence(name=name, boxes=[], source="<missing>")
        else:
            preds[name] = read_predictions(p_path, name=name, detections=detections)
    if missing and not allow_missing:
        shown = ", ".join(missing[:5]) + (" ..." if len(missing) > 5 else "")
        raise InputError(f"{pred}: no predictions for {len(missing)} sequence(s): {shown}")
    return gts, preds
