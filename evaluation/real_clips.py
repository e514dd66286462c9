"""Ground truth of the real drone-detection-dataset clips as evaluation sequences."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from evaluation import real_footage as rf
from evaluation.sequences import Sequence, sequence_from_gt_objects


def clip_sequence(clip: rf.ClipInfo, split: str = "", max_gap: int = 5, max_jump: float = 2.0) -> Sequence:
    """One clip's labels with derived track ids (``real_footage.link_tracks``) and its descriptors."""
    objects = rf.link_tracks(rf.read_labels(clip), max_gap=max_gap, max_jump=max_jump)
    meta = {
        "description": f"{clip.sensor} {clip.cls}",
        "modality": clip.modality,
        "distance_bin": clip.distance_bin,
        "class": clip.cls,
        "source": clip.source,
        "video": str(clip.video_path),
        "width": clip.width,
        "height": clip.height,
        "fps": clip.fps,
    }
    if split:
        meta["split"] = split
    return sequence_from_gt_objects(clip.name, objects, num_frames=clip.frames, meta=meta)


def real_clip_sequences(
    split: Literal["train", "val", "all"] = "val",
    sensor: Literal["IR", "RGB", "all"] = "all",
    root: str | Path | None = None,
    val_fraction: float = 0.2,
    limit: int = 0,
) -> dict[str, Sequence]:
    """Ground truth of the clips of one split (``real_footage.split_clips``), by clip name.

    Args:
        split: which clips.
        sensor: restrict to one sensor.
        root: dataset root (default ``real_footage.default_root()``).
        val_fraction: validation share per (sensor, class) group.
        limit: at most this many clips, in name order (0: all).
    """
    clips = rf.read_manifest(Path(root) if root else None)
    if sensor != "all":
        clips = [c for c in clips if c.sensor == sensor]
    train, val = rf.split_clips(clips, val_fraction=val_fraction)
    chosen = {"train": train, "val": val, "all": train + val}[split]
    val_set = set(val)
    chosen = sorted(chosen, key=lambda c: c.name)[: limit or None]
    return {c.name: clip_sequence(c, "val" if c in val_set else "train") for c in chosen}
