"""One frame through the stages: ego-motion -> detection -> tracking -> classification -> geometry.

Ego-motion and detection both read only the new frame (ego-motion keeps the previous frame's track
boxes out of its fit), so with ``overlap_egomotion`` the ego-motion runs on a worker thread while the
detector runs on the caller's. Both are native code that releases the GIL (OpenCV's flow and RANSAC,
onnxruntime's session), and the detector's parallel sections leave a core idle at each of their
joins, which the flow then fills. The results are the same as in sequence: only the wall time differs.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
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
    # Run ego-motion on a worker thread, beside the detector (see the module docstring).
    overlap_egomotion: bool = False
    _last_boxes: list = field(default_factory=list, init=False, repr=False)
    _pool: ThreadPoolExecutor | None = field(default=None, init=False, repr=False)

    def _egomotion(self, frame: Frame, attitude: Attitude | None, boxes: list) -> tuple[Homography, float]:
        """The ego-motion stage and its own duration (ms), on whichever thread calls it."""
        t = self.clock()
        H = self.egomotion.update(frame, attitude, exclude_boxes=boxes)  # noqa: N806
        return H, (self.clock() - t) * 1e3

    def close(self) -> None:
        """Stop the ego-motion worker thread, if one was started (a later frame starts it again)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def process(
        self, frame: Frame, attitude: Attitude | None = None, position: VehiclePosition | None = None
    ) -> FrameResult:
        """Run every stage on ``frame``; ``attitude``/``position`` may be None (no telemetry)."""
        clock = self.clock
        t0 = clock()
        # Last frame's targets move by themselves: keep them out of the background-motion fit.
        pending = None
        if self.overlap_egomotion:
            if self._pool is None:
                self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="egomotion")
            pending = self._pool.submit(self._egomotion, frame, attitude, self._last_boxes)
        else:
            H, ego_ms = self._egomotion(frame, attitude, self._last_boxes)  # noqa: N806
        t1 = clock()
        dets = self._detect(frame)
        t_det = clock()
        if pending is not None:
            H, ego_ms = pending.result()  # noqa: N806  (re-raises the stage's exception here)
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
            "egomotion": ego_ms,
            "detect": (t_det - t1) * 1e3,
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

    def _detect(self, frame: Frame) -> list[Detection]:
        """The detector's boxes for ``frame``, each with its look when ``appearance`` is set."""
        dets = self.detector.detect(frame)
        if self.appearance is not None:  # the tracker tells look-alike re-entries apart by it
            for d in dets:
                if d.embedding is None:
                    d.embedding = self.appearance(frame.image, d.box)
        return dets
