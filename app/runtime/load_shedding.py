"""Load shedding on a live source: the detector's mirrored-frame pass goes while frames run late.

A live camera does not wait: when a frame takes longer than the camera's frame interval, the capture
queue drops the frames that arrived meanwhile, and the tracker then sees targets jump by several
frames' motion. The detector's flip test-time augmentation (a second pass over the mirrored frame)
is the largest piece of optional work in a frame, nearly half of the real RGB camera's detect stage.
On a companion computer whose CPU is taken by its neighbours (the video encoder, a MAVLink router), the
shedder turns that pass off while the frames do not fit the interval and back on once they would fit
with it: the pipeline keeps the camera's rate at a small cost in detection, instead of dropping frames.

The frame interval to hold is the camera's own, measured from the capture times of the frames it
delivers (a gap over which the capture queue dropped frames counts as that many intervals); until a
window of them is in, the rate the source reports stands in. Decisions are taken on the median of a
short window, so a single slow frame (a classifier spike, a page fault) changes nothing. While the
pass is off, its cost is estimated from the detect stage's median with and without it; where that
estimate is stale (the load changed), a periodic probe turns it back on for one window to measure
again.
"""

from __future__ import annotations

import logging
from collections import deque
from statistics import median
from typing import Any, Protocol

log = logging.getLogger(__name__)

WINDOW = 30  # frames per decision (a second at 30 fps: a passing hiccup sheds nothing)
WARMUP = 30  # first frames not judged: a model's first runs are slow (allocations, cold caches)
SHED_ABOVE = 1.0  # off when the median frame takes longer than this share of the frame interval
RESTORE_BELOW = 0.85  # back on when the median frame plus the pass's cost fits in this share
PROBE_EVERY = 150  # frames between probes while off (5 s at 30 fps)


class FlipPass(Protocol):
    """A detector whose mirrored-frame pass can be switched between frames."""

    flip_tta: bool


class LoadShedder:
    """Switches ``detector.flip_tta`` off while a live source's frames run late, and back on.

    Feed it every frame's stage timings (``observe``); it only acts on a detector that runs the pass
    by configuration, and never turns on a pass the configuration left off.
    """

    def __init__(self, detector: FlipPass, interval_ms: float) -> None:
        self.detector = detector
        self.interval_ms = interval_ms  # the reported rate's, until the capture times say otherwise
        self._gaps: deque[float] = deque(maxlen=WINDOW)  # ms per camera frame between deliveries
        self._last_t: float | None = None
        self._frames: deque[float] = deque(maxlen=WINDOW)
        self._detect: dict[bool, deque[float]] = {True: deque(maxlen=WINDOW), False: deque(maxlen=WINDOW)}
        self._since_switch = 0
        self._seen = 0
        self.frames_shed = 0  # frames processed with the pass off
        self.switches_off = 0

    @classmethod
    def for_source(cls, detector: Any, fps: float | None) -> LoadShedder | None:
        """A shedder for ``detector`` on a live source of ``fps`` frames a second, or None when there is
        nothing to shed (no flip pass configured) or no frame interval to hold (unknown rate)."""
        if not getattr(detector, "flip_tta", False) or not fps or fps <= 0:
            return None
        return cls(detector, 1000.0 / fps)

    def observe(self, timings_ms: dict[str, float], timestamp: float | None = None, dropped: int = 0) -> None:
        """Note one processed frame (its ``frame`` and ``detect`` times, its capture ``timestamp`` in
        seconds and the frames the source ``dropped`` before it) and switch the pass if due."""
        self._note_capture(timestamp, dropped)
        self._seen += 1
        if self._seen <= WARMUP:
            return
        on = self.detector.flip_tta
        self._frames.append(timings_ms.get("frame", 0.0))
        self._detect[on].append(timings_ms.get("detect", 0.0))
        self._since_switch += 1
        if not on:
            self.frames_shed += 1
        if self._since_switch < WINDOW:
            return  # the window still holds frames of the other setting
        late = median(self._frames)
        if on and late > SHED_ABOVE * self.interval_ms:
            self._switch(False)
            self.switches_off += 1
            # The first time is news; the probes that follow under the same load are not.
            (log.info if self.switches_off == 1 else log.debug)(
                "frames take %.0f ms against the camera's %.0f ms: the detector's mirrored pass is off "
                "until they fit",
                late,
                self.interval_ms,
            )
        elif not on and (self._would_fit(late) or self._since_switch >= PROBE_EVERY):
            self._switch(True)

    def _note_capture(self, timestamp: float | None, dropped: int) -> None:
        if timestamp is None:
            return
        if self._last_t is not None and timestamp > self._last_t:
            self._gaps.append(1e3 * (timestamp - self._last_t) / (1 + max(0, dropped)))
            if len(self._gaps) == WINDOW:
                self.interval_ms = median(self._gaps)
        self._last_t = timestamp

    def _would_fit(self, late_ms: float) -> bool:
        with_pass, without = self._detect[True], self._detect[False]
        if len(with_pass) < WINDOW or len(without) < WINDOW:
            return False
        cost = max(0.0, median(with_pass) - median(without))
        return late_ms + cost <= RESTORE_BELOW * self.interval_ms

    def _switch(self, on: bool) -> None:
        self.detector.flip_tta = on
        self._frames.clear()
        self._since_switch = 0

    def report(self) -> dict[str, Any]:
        """What the summary and the Zenoh status record: the frame interval held, whether the pass runs
        now and how often it was off."""
        return {
            "interval_ms": round(self.interval_ms, 2),
            "flip_pass_on": bool(self.detector.flip_tta),
            "frames_without_flip_pass": self.frames_shed,
            "times_shed": self.switches_off,
        }
