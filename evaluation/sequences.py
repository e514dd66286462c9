"""The evaluation's data model: boxes of one sequence, ground truth or predictions.

Frames are 0-based everywhere inside the evaluation (MOTChallenge files are 1-based on disk and
converted when read / written); boxes are xyxy pixels like the rest of the project.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from perception.types import GTObject


@dataclass(frozen=True)
class EvalBox:
    """One box in one frame: a ground-truth object or a predicted track/detection."""

    frame: int  # 0-based
    track_id: int
    box: tuple[float, float, float, float]  # xyxy pixels
    score: float = 1.0
    label: str | None = None  # class name; None when the source has none ("unknown" is a label)
    distance_m: float | None = None
    visibility: float = 1.0

    @property
    def center(self) -> tuple[float, float]:
        return ((self.box[0] + self.box[2]) / 2.0, (self.box[1] + self.box[3]) / 2.0)


@dataclass
class Sequence:
    """All boxes of one sequence (scenario or clip).

    ``num_frames`` comes from ``seqinfo.ini`` when there is one; otherwise it is the last frame
    with a box plus one (see :meth:`frame_count`). ``meta`` holds free-form descriptors shown in
    reports (``description``, ``camera``, ``distance_bin`` ...).
    """

    name: str
    boxes: list[EvalBox]
    num_frames: int | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    source: str = ""  # file it was read from, for messages

    def frame_count(self, other: Sequence | None = None) -> int:
        """Frames to evaluate: the declared length, else the last frame seen (in either sequence) + 1."""
        if self.num_frames is not None:
            return int(self.num_frames)
        last = max((b.frame for b in self.boxes), default=-1)
        if other is not None:
            last = max(last, max((b.frame for b in other.boxes), default=-1))
        return last + 1

    def by_frame(self, num_frames: int) -> list[list[EvalBox]]:
        """Boxes grouped per frame index ``0 .. num_frames-1`` (boxes outside are dropped)."""
        out: list[list[EvalBox]] = [[] for _ in range(num_frames)]
        for b in self.boxes:
            if 0 <= b.frame < num_frames:
                out[b.frame].append(b)
        return out

    @property
    def track_ids(self) -> set[int]:
        return {b.track_id for b in self.boxes}

    def has_labels(self) -> bool:
        """True when at least one box carries a class label."""
        return any(b.label is not None for b in self.boxes)


def sequence_from_gt_objects(
    name: str, objects: Iterable[GTObject], num_frames: int | None = None, meta: dict[str, Any] | None = None
) -> Sequence:
    """Ground truth from the simulator's / real loader's :class:`GTObject` list."""
    boxes = [
        EvalBox(
            frame=o.frame,
            track_id=o.track_id,
            box=tuple(float(v) for v in o.box),
            score=1.0,
            label=o.class_name,
            distance_m=o.distance_m,
            visibility=o.visibility,
        )
        for o in objects
    ]
    return Sequence(name=name, boxes=boxes, num_frames=num_frames, meta=dict(meta or {}))
