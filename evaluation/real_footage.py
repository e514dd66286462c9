"""Loader for the real drone-detection-dataset clips (IR 320x256, RGB 640x512, CC0).

Yields decoded frames with their ground-truth boxes, derives track identities (the dataset has
none) by linking boxes by proximity, and splits clips reproducibly into train/validation.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import cv2
import numpy as np

from common.errors import InputError
from perception.types import GTObject

DEFAULT_ROOT = Path(__file__).resolve().parents[1].parent / "shared" / "datasets" / "drone-detection-dataset"


@dataclass(frozen=True)
class ClipInfo:
    """One row of ``manifest.csv``."""

    name: str  # e.g. IR_DRONE_001 or V_BIRD_012
    sensor: str  # "IR" | "RGB"
    cls: str  # lower-case primary class of the clip
    width: int
    height: int
    fps: float
    frames: int
    max_boxes_per_frame: int
    distance_bin: str  # CLOSE | MEDIUM | DISTANT
    source: str
    video_path: Path
    label_path: Path

    @property
    def modality(self) -> str:
        return "ir" if self.sensor == "IR" else "rgb"


def default_root() -> Path:
    """Dataset root: ``$EYEINSKY_REAL_DATA`` if set, else ``../shared/datasets/...``."""
    import os

    env = os.environ.get("EYEINSKY_REAL_DATA")
    return Path(env) if env else DEFAULT_ROOT


@contextlib.contextmanager
def _text_csv(path: Path) -> Iterator[TextIO]:
    """The open CSV; a file that is not UTF-8 text or not CSV becomes one :class:`InputError`."""
    try:
        with path.open(newline="", encoding="utf-8") as f:
            yield f
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a CSV file (not UTF-8 text)") from None
    except csv.Error as exc:
        raise InputError(f"{path}: not a CSV file ({exc})") from None


def read_manifest(root: Path | None = None) -> list[ClipInfo]:
    """Read the clip manifest; raise :class:`InputError` naming the file if it is missing."""
    root = Path(root) if root else default_root()
    path = root / "manifest.csv"
    if not path.is_file():
        raise InputError(f"{path}: dataset manifest not found (set EYEINSKY_REAL_DATA)")
    clips = []
    with _text_csv(path) as f:
        for lineno, row in enumerate(csv.DictReader(f), start=2):
            try:
                sensor = row["sensor"]
                clips.append(
                    ClipInfo(
                        name=row["video"],
                        sensor=sensor,
                        cls=row["cls"].lower(),
                        width=int(row["width"]),
                        height=int(row["height"]),
                        fps=float(row["fps"]),
                        frames=int(row["frames_decoded"]),
                        max_boxes_per_frame=int(row["max_boxes_per_frame"]),
                        distance_bin=row["distance_bin"],
                        source=row.get("drone_type_or_source") or "",
                        video_path=root / "videos" / sensor / f"{row['video']}.mp4",
                        label_path=root / "labels" / sensor / f"{row['video']}.csv",
                    )
                )
            except (KeyError, ValueError) as exc:
                raise InputError(f"{path}:{lineno}: malformed manifest row ({exc})") from None
    return clips


def read_labels(clip: ClipInfo) -> dict[int, list[tuple[str, tuple[float, float, float, float]]]]:
    """Boxes per 0-based frame index: ``{frame: [(class, (x1, y1, x2, y2)), ...]}``."""
    out: dict[int, list[tuple[str, tuple[float, float, float, float]]]] = {}
    if not clip.label_path.is_file():
        raise InputError(f"{clip.label_path}: label file not found")
    with _text_csv(clip.label_path) as f:
        reader = csv.reader(f)
        next(reader, None)
        for lineno, row in enumerate(reader, start=2):
            try:
                frame = int(row[0]) - 1
                x, y, w, h = (float(v) for v in row[2:6])
            except (IndexError, ValueError):
                raise InputError(f"{clip.label_path}:{lineno}: malformed label line {row!r}") from None
            if frame < 0 or w <= 0 or h <= 0 or not all(map(math.isfinite, (x, y, w, h))):
                raise InputError(f"{clip.label_path}:{lineno}: invalid box {row!r}")
            out.setdefault(frame, []).append((row[1].lower(), (x, y, x + w, y + h)))
    return out


def link_tracks(
    labels: dict[int, list[tuple[str, tuple[float, float, float, float]]]],
    max_gap: int = 5,
    max_jump: float = 2.0,
) -> list[GTObject]:
    """Derive track IDs: link each box to the nearest live track of the same class.

    A box joins a track if its centre is within ``max_jump`` box diagonals of the track's last box
    and the track was seen at most ``max_gap`` frames ago; otherwise it starts a new identity.
    """
    objects: list[GTObject] = []
    live: list[dict] = []  # {"id", "cls", "box", "frame"}
    next_id = 1
    for frame in sorted(labels):
        live = [t for t in live if frame - t["frame"] <= max_gap]
        taken: set[int] = set()
        for cls, box in labels[frame]:
            cx, cy = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
            diag = math.hypot(box[2] - box[0], box[3] - box[1])
            best, best_d = None, float("inf")
            for t in live:
                if t["cls"] != cls or t["id"] in taken:
                    continue
                tb = t["box"]
                d = math.hypot(cx - (tb[0] + tb[2]) / 2, cy - (tb[1] + tb[3]) / 2)
                limit = max_jump * max(diag, math.hypot(tb[2] - tb[0], tb[3] - tb[1]), 4.0)
                if d < limit and d < best_d:
                    best, best_d = t, d
            if best is None:
                best = {"id": next_id, "cls": cls}
                next_id += 1
                live.append(best)
            best["box"], best["frame"] = box, frame
            taken.add(best["id"])
            objects.append(GTObject(frame=frame, track_id=best["id"], class_name=cls, box=box))
    return objects


def iter_frames(clip: ClipInfo, step: int = 1) -> Iterator[tuple[int, np.ndarray]]:
    """Decode a clip, yielding ``(frame_index, BGR image)`` for every ``step``-th frame."""
    if not clip.video_path.is_file():
        raise InputError(f"{clip.video_path}: video not found")
    cap = cv2.VideoCapture(str(clip.video_path))
    if not cap.isOpened():
        raise InputError(f"{clip.video_path}: cannot open video")
    try:
        idx = 0
        while True:
            ok, img = cap.read()
            if not ok:
                break
            if idx % step == 0:
                yield idx, img
            idx += 1
    finally:
        cap.release()


def split_of(clip_name: str, val_fraction: float = 0.2, seed: str = "eyeinsky-v1") -> str:
    """Reproducible clip-level split: ``"val"`` or ``"train"`` from a hash of the clip name."""
    h = int(hashlib.sha256(f"{seed}:{clip_name}".encode()).hexdigest()[:8], 16)
    return "val" if (h % 10_000) / 10_000 < val_fraction else "train"


def split_clips(
    clips: list[ClipInfo], val_fraction: float = 0.2, seed: str = "eyeinsky-v1"
) -> tuple[list[ClipInfo], list[ClipInfo]]:
    """Split clips into (train, val), stratified by sensor and class so every class is validated."""
    train, val = [], []
    groups: dict[tuple[str, str], list[ClipInfo]] = {}
    for c in clips:
        groups.setdefault((c.sensor, c.cls), []).append(c)
    for _, group in sorted(groups.items()):
        ranked = sorted(group, key=lambda c: hashlib.sha256(f"{seed}:{c.name}".encode()).hexdigest())
        n_val = max(1, round(len(group) * val_fraction)) if len(group) > 1 else 0
        val.extend(ranked[:n_val])
        train.extend(ranked[n_val:])
    return train, val
