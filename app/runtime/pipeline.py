"""One frame through the stages: ego-motion -> detection -> tracking -> classification -> geometry."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from perception.types import Attitude, Detection, Frame, FrameResult, Homography, Track, VehiclePosition

STAGES = ("egomotion", "detect", "track", "classify", "geometry")


class EgoMotion(Protocol):
    def update(self, frame: Frame, attitude: Attitude | None, exclude_boxes=None) -> Homography: ...


class Detector(Protocol):
    def detect(self, frame: Frame) -> list[Detection]: ...


class Tracker(Protocol):
    def update(
        self,
        dets: list[Detection],
        H: Homography,  # noqa: N803
        timestamp: float,
        image_size: tuple[int, int] | None = None,
    ) -> list[Track]: ...


class Classifier(Protocol):
    def update(self, frame: Frame, tracks: list[Track]) -> list[Track]: ...


class Geometry(Protocol):
    def annotate(
        self, track: Track, frame: Frame, attitude: Attitude | None, position: VehiclePosition | None
    ) -> Track: ...


@dataclass
class Pipeline:
    """The per-frame stages, each timed into ``FrameResult.timings_ms`` (plus ``total``)."""

    egomotion: EgoMotion
    detector: Detector
    tracker: Tracker
    classifier: Classifier
    geometry: Geometry
    clock: Callable[[], float] = time.perf_counter
    # Fills Detection.embedding of detections that have none (e.g. box contrast), or None.
    appearance: Callable[[np.ndarray, np.ndarray], np.ndarray | None] | None = None
    _last_boxes: list = field(default_factory=list, init=False, repr=False)

    def process(
        self, frame: Frame, attitude: Attitude | None = None, position: VehiclePosition | None = None
    ) -> FrameResult:
        """Run every stage on ``frame``; ``attitude``/``position`` may be None (no telemetry)."""
        clock = self.clock
        t0 = clock()
        # Last frame's targets move by themselves: keep them out of the background-motion fit.
        H = self.egomotion.update(frame, attitude, exclude_boxes=self._last_boxes)  # noqa: N806
        t1 = clock()
        dets = self.detector.detect(frame)
        if self.appearance is not None:  # the tracker tells look-alike re-entries apart by it
            for d in dets:
                if d.embedding is None:
                    d.embedding = self.appearance(frame.image, d.box)
        t2 = clock()
        h, w = frame.image.shape[:2]
        tracks = self.tracker.update(dets, H, frame.timestamp, (w, h))
        t3 = clock()
        tracks = self.classifier.update(frame, tracks)
        t4 = clock()
        tracks = [self.geometry.annotate(t, frame, attitude, position) for t in tracks]
        t5 = clock()
        self._last_boxes = [t.box for t in tracks if t.time_since_update == 0]
        timings = {
            "egomotion": (t1 - t0) * 1e3,
            "detect": (t2 - t1) * 1e3,
            "track": (t3 - t2) * 1e3,
            "classify": (t4 - t3) * 1e3,
            "geometry": (t5 - t4) * 1e3,
            "total": (t5 - t0) * 1e3,
        }
        return FrameResult(
            frame=frame,
            tracks=tracks,
            detections=dets,
            homography=H,
            attitude=attitude,
            position=position,
            timings_ms=timings,
        )
