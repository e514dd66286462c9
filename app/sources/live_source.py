"""Live cameras and streams: a capture thread keeps the latest frames; older ones are dropped and counted."""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from typing import Any

import cv2

from app.errors import InputError
from app.sources.base import SourceInfo, SourceItem
from perception.types import CameraIntrinsics, Frame, Modality

log = logging.getLogger(__name__)


def open_capture(spec: str) -> Any:
    """``cv2.VideoCapture`` for a camera index, a URL or a GStreamer pipeline (contains ``!``)."""
    if spec.isdigit():
        return cv2.VideoCapture(int(spec))
    if "!" in spec:
        return cv2.VideoCapture(spec, cv2.CAP_GSTREAMER)
    return cv2.VideoCapture(spec)


class LiveSource:
    """Reads a live capture on its own thread so the pipeline always gets the newest frame.

    The thread pushes into a bounded deque (``queue_size``); when it is full the oldest frame is
    discarded and counted, and the count since the previous item rides on the next
    :class:`SourceItem`. Timestamps are the host monotonic clock at grab time (the clock the
    MAVLink bridge maps attitude onto). When no frame arrives for ``read_timeout_s`` (camera
    unplugged, RTSP stream dropped by a radio link) the capture is reopened with growing pauses for
    up to ``reconnect_s`` seconds; only then does the stream end, with a warning, instead of hanging.
    """

    def __init__(
        self,
        spec: str,
        modality: Modality = "rgb",
        *,
        hfov_rad: float = 0.6,
        queue_size: int = 1,
        read_timeout_s: float = 2.0,
        reconnect_s: float = 0.0,
        capture_factory: Callable[[str], Any] = open_capture,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._spec = spec
        self._factory = capture_factory
        self._reconnect_s = reconnect_s
        self.reconnects = 0
        self._cap = capture_factory(spec)
        if self._cap is None or not self._cap.isOpened():
            raise InputError(f"{spec}: cannot open camera/stream")
        ok, first = self._cap.read()
        if not ok or first is None:
            self._cap.release()
            raise InputError(f"{spec}: camera/stream opened but delivers no frames")
        self._clock = clock
        h, w = first.shape[:2]
        rate = float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)
        rate = rate if 0.0 < rate < 1000.0 else 30.0
        self.info = SourceInfo(
            name=spec,
            modality=modality,
            fps=rate,
            intrinsics=CameraIntrinsics.from_hfov(w, h, hfov_rad),
            live=True,
        )
        self.warnings: list[str] = []
        self._modality: Modality = modality
        self._timeout = read_timeout_s
        self._buf: deque[tuple[Any, float, int]] = deque()
        self._size = queue_size
        self._cond = threading.Condition()
        self._dropped = 0
        self._ended = False
        self._stop = threading.Event()
        self._seq = 0
        self._push(first, self._clock())
        self._thread = threading.Thread(target=self._reader, name=f"capture:{spec}", daemon=True)
        self._thread.start()

    @property
    def dropped(self) -> int:
        """Frames discarded so far because the pipeline was slower than the camera."""
        return self._dropped

    def _push(self, img: Any, t: float) -> None:
        with self._cond:
            if len(self._buf) >= self._size:
                self._buf.popleft()
                self._dropped += 1
            self._buf.append((img, t, self._seq))
            self._seq += 1
            self._cond.notify()

    def _warn(self, msg: str) -> None:
        log.warning(msg)
        self.warnings.append(msg)

    def _reopen_once(self) -> None:
        """One attempt to reopen the capture; a failure leaves a closed one that reads nothing."""
        try:
            self._cap.release()
            cap = self._factory(self._spec)
        except Exception as exc:  # a failed reopen is one more attempt, not the end of the process
            log.debug("reopen %s failed: %s", self._spec, exc)
            return
        if cap is not None:
            self._cap = cap

    def _reader(self) -> None:
        last_ok = self._clock()
        outage = False  # reopening after a loss
        pause = 0.25
        try:
            while not self._stop.is_set():
                ok, img = self._cap.read() if self._cap.isOpened() else (False, None)
                now = self._clock()
                if ok and img is not None:
                    if outage:
                        self.reconnects += 1
                        self._warn(f"{self.info.name}: reconnected (reconnect #{self.reconnects})")
                        outage, pause = False, 0.25
                    last_ok = now
                    self._push(img, now)
                elif now - last_ok > self._timeout:
                    quiet = f"{self.info.name}: no frame for {now - last_ok:.1f} s"
                    # The budget runs from the last good frame, so a capture that opens but never
                    # delivers cannot keep the run alive forever.
                    if self._reconnect_s > 0 and now - last_ok < self._timeout + self._reconnect_s:
                        if not outage:
                            self._warn(f"{quiet}; reconnecting for up to {self._reconnect_s:g} s")
                            outage = True
                        self._reopen_once()
                        self._stop.wait(pause)  # growing pauses: 0.25, 0.5, 1, 2, 2 ... s
                        pause = min(2 * pause, 2.0)
                        continue
                    self._warn(f"{quiet}; camera/stream lost, stopping")
                    break
                else:
                    time.sleep(0.005)
        except Exception as exc:  # a backend crash must end the stream, not the process
            self._warn(f"{self.info.name}: capture failed ({type(exc).__name__}: {exc}); stopping")
        finally:
            with self._cond:
                self._ended = True
                self._cond.notify()

    def __iter__(self) -> Iterator[SourceItem]:
        reported = 0
        while True:
            with self._cond:
                while not self._buf and not self._ended:
                    self._cond.wait(timeout=0.1)
                if not self._buf:
                    return
                img, t, seq = self._buf.popleft()
                dropped_now = self._dropped
            frame = Frame(
                image=img,
                timestamp=t,
                seq=seq,
                modality=self._modality,
                intrinsics=self.info.intrinsics,
                source_id="cam0",
            )
            yield SourceItem(frame=frame, dropped_before=dropped_now - reported)
            reported = dropped_now

    def close(self) -> None:
        """Stop the capture thread and release the device."""
        self._stop.set()
        self._thread.join(timeout=self._timeout + 1.0)
        self._cap.release()
