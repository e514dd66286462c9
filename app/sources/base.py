"""What every frame source yields, and the guard that keeps odd streams from reaching the stages."""

from __future__ import annotations

import logging
import math
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from typing import Protocol

import cv2

from perception.types import Attitude, CameraIntrinsics, Frame, GTObject, Modality, VehiclePosition

log = logging.getLogger(__name__)


@dataclass
class SourceItem:
    """One frame with what the source knows about it.

    ``attitude``/``position`` are set by sources that carry telemetry with each frame (the
    simulator); others leave them ``None`` and the run reads an attitude buffer instead.
    ``dropped_before`` counts frames a live source discarded since the previous item.
    """

    frame: Frame
    attitude: Attitude | None = None
    position: VehiclePosition | None = None
    gt: list[GTObject] | None = None
    dropped_before: int = 0


@dataclass
class SourceInfo:
    """Static facts about a source, known once it is open."""

    name: str
    modality: Modality
    fps: float
    intrinsics: CameraIntrinsics
    live: bool
    num_frames: int | None = None  # None for live streams
    simulated: bool = False
    extra: dict = field(default_factory=dict)
    modality_reason: str = ""  # why this modality: configured, or guessed from the first frame


class FrameSource(Protocol):
    """An iterable of :class:`SourceItem`; ``warnings`` collects what went wrong without stopping the run."""

    info: SourceInfo
    warnings: list[str]

    def __iter__(self) -> Iterator[SourceItem]: ...

    def close(self) -> None: ...


class StreamGuard:
    """Normalises a stream so the stages always see one frame size and increasing timestamps.

    A frame whose size differs from the first one is resized to the first size (the tracker's
    state, the intrinsics and the video writer all assume one size); a timestamp that does not
    increase is replaced by the previous one plus a nominal frame interval. Each kind of problem
    is reported once in ``warnings`` and counted in ``counts``.
    """

    def __init__(self, fps: float, warnings: list[str]) -> None:
        self._dt = 1.0 / fps if fps > 0 else 1.0 / 30.0
        self._size: tuple[int, int] | None = None
        self._last_t: float | None = None
        self.warnings = warnings
        self.counts = {"resized": 0, "timestamps_fixed": 0}

    def _warn_once(self, key: str, msg: str) -> None:
        if self.counts[key] == 1:
            log.warning(msg)
            self.warnings.append(msg)

    def apply(self, frame: Frame) -> Frame:
        """Return ``frame`` (or a corrected copy) ready for the stages."""
        h, w = frame.image.shape[:2]
        if self._size is None:
            self._size = (w, h)
        elif (w, h) != self._size:
            self.counts["resized"] += 1
            W, H = self._size  # noqa: N806
            self._warn_once(
                "resized", f"frame {frame.seq}: size changed from {W}x{H} to {w}x{h}; resizing to {W}x{H}"
            )
            frame = replace(frame, image=cv2.resize(frame.image, (W, H), interpolation=cv2.INTER_AREA))
        t = frame.timestamp
        if self._last_t is None and not math.isfinite(t):
            frame.timestamp = t = 0.0
        if self._last_t is not None and not (t > self._last_t):
            self.counts["timestamps_fixed"] += 1
            fixed = self._last_t + self._dt
            self._warn_once(
                "timestamps_fixed",
                f"frame {frame.seq}: timestamp {t:.6f} s does not increase (previous {self._last_t:.6f} s); "
                "using the previous one plus one frame interval",
            )
            frame.timestamp = fixed
        self._last_t = frame.timestamp
        return frame
