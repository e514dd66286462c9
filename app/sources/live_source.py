"""Live cameras and streams: a capture thread keeps the latest frames; older ones are dropped and counted."""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from functools import partial
from typing import Any, Protocol

import cv2

from app.errors import InputError
from app.sources.base import SourceInfo, SourceItem
from app.sources.modality_guess import RequestedModality, read_ahead, resolve_modality
from perception.types import CameraIntrinsics, Frame, Modality

log = logging.getLogger(__name__)


class StopRequest(Protocol):
    """What :meth:`LiveSource.stop_on` watches (``app.runtime.signals.StopFlag`` is one)."""

    def is_set(self) -> bool: ...


def open_capture(
    spec: str, *, open_timeout_s: float | None = None, read_timeout_s: float | None = None
) -> Any:
    """``cv2.VideoCapture`` for a camera index, a URL or a GStreamer pipeline (contains ``!``).

    Args:
        spec: camera index, ``scheme://`` URL or GStreamer pipeline.
        open_timeout_s: for a URL, how long FFmpeg may take to connect and probe the stream.
        read_timeout_s: for a URL, how long one ``read()`` may wait for a frame.

    Returns:
        The capture; check ``isOpened()``.
    """
    if spec.isdigit():
        return cv2.VideoCapture(int(spec))
    if "!" in spec:
        return cv2.VideoCapture(spec, cv2.CAP_GSTREAMER)
    if "://" in spec:
        # FFmpeg's own limit is 30 s for both; a stalled stream would hold read() (and so the
        # source's timeout, its reconnects and a stop request) that long.
        params: list[int] = []
        if open_timeout_s is not None:
            params += [cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, max(1, round(open_timeout_s * 1000))]
        if read_timeout_s is not None:
            params += [cv2.CAP_PROP_READ_TIMEOUT_MSEC, max(1, round(read_timeout_s * 1000))]
        if params:
            return cv2.VideoCapture(spec, cv2.CAP_FFMPEG, params)
    return cv2.VideoCapture(spec)


def _call_interruptibly(fn: Callable[[], Any], discard: Callable[[Any], None]) -> Any:
    """``fn()`` on a helper thread, waited for in short steps so a signal is handled at once.

    A signal handler runs only between Python bytecodes, so SIGINT during a blocking C call (an
    FFmpeg open) would wait for the call to return. If the wait is interrupted, ``discard`` gets
    the result once ``fn`` does finish, so nothing it opened is leaked.
    """
    done = threading.Event()
    lock = threading.Lock()
    box: dict[str, Any] = {}

    def run() -> None:
        try:
            box["value"] = fn()
        except BaseException as exc:  # re-raised in the waiting thread
            box["error"] = exc
        with lock:
            box["finished"] = True
            orphaned = box.get("abandoned", False)
        if orphaned and "value" in box:
            discard(box["value"])
        done.set()

    threading.Thread(target=run, name="capture-open", daemon=True).start()
    try:
        while not done.wait(0.1):
            pass
    except BaseException:
        with lock:
            box["abandoned"] = True
            finished = box.get("finished", False)
        if finished and "value" in box:
            discard(box["value"])
        raise
    if "error" in box:
        raise box["error"]
    return box["value"]


class LiveSource:
    """Reads a live capture on its own thread so the pipeline always gets the newest frame.

    The thread pushes into a bounded deque (``queue_size``); when it is full the oldest frame is
    discarded and counted, and the count since the previous item rides on the next
    :class:`SourceItem`. Timestamps are the host monotonic clock at grab time (the clock the
    MAVLink bridge maps attitude onto). When no frame arrives for ``read_timeout_s`` (camera
    unplugged, RTSP stream dropped by a radio link) the capture is reopened with growing pauses for
    up to ``reconnect_s`` seconds; only then does the stream end, with a warning, instead of hanging.

    For a URL the default capture gets FFmpeg timeouts from these values (one read waits at most
    ``read_timeout_s``, one open ``2 * read_timeout_s``), so a silent server cannot hold the
    capture for FFmpeg's default 30 s. Iteration ends within 0.1 s of :meth:`stop`, :meth:`close`
    or a flag given to :meth:`stop_on` being set, even while no frame arrives.
    """

    def __init__(
        self,
        spec: str,
        modality: RequestedModality = "rgb",
        *,
        hfov_rad: float = 0.6,
        queue_size: int = 1,
        read_timeout_s: float = 2.0,
        reconnect_s: float = 0.0,
        capture_factory: Callable[[str], Any] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if capture_factory is None:
            # Opening involves several round trips (connect, handshake, probing the first
            # packets), so it gets twice the time a single read does.
            capture_factory = partial(
                open_capture, open_timeout_s=2 * read_timeout_s, read_timeout_s=read_timeout_s
            )
        self._spec = spec
        self._factory = capture_factory
        self._reconnect_s = reconnect_s
        self.reconnects = 0
        self._cap, first = _call_interruptibly(self._open_first, lambda opened: opened[0].release())
        self._clock = clock
        first_t = clock()
        looked_at: list[tuple[Any, float]] = []  # frames the modality guess read past the first

        def keep(img: Any) -> None:
            looked_at.append((img, self._clock()))

        modality, modality_reason = resolve_modality(modality, read_ahead(first, self._cap.read, keep))
        h, w = first.shape[:2]
        rate = float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)
        rate = rate if 0.0 < rate < 1000.0 else 30.0
        self.info = SourceInfo(
            name=spec,
            modality=modality,
            fps=rate,
            intrinsics=CameraIntrinsics.from_hfov(w, h, hfov_rad),
            live=True,
            extra={"intrinsics_from": "source.hfov_rad"},
            modality_reason=modality_reason,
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
        self._stop_request: StopRequest | None = None
        self._seq = 0
        self._push(first, first_t)
        for img, t in looked_at:  # delivered like any other frame (or counted as dropped)
            self._push(img, t)
        self._thread = threading.Thread(target=self._reader, name=f"capture:{spec}", daemon=True)
        self._thread.start()

    def _open_first(self) -> tuple[Any, Any]:
        cap = self._factory(self._spec)
        if cap is None or not cap.isOpened():
            if cap is not None:
                cap.release()
            raise InputError(f"{self._spec}: cannot open camera/stream")
        ok, first = cap.read()
        if not ok or first is None:
            cap.release()
            raise InputError(f"{self._spec}: camera/stream opened but delivers no frames")
        return cap, first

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
                if self._stop.is_set():  # a stop during a stalled read is not a lost camera
                    break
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
            # Released here, never from another thread while a read() may still be running in it.
            self._cap.release()
            with self._cond:
                self._ended = True
                self._cond.notify()

    def _stopping(self) -> bool:
        if self._stop_request is not None and self._stop_request.is_set():
            self._stop.set()  # the reader stops reconnecting too
        return self._stop.is_set()

    def stop(self) -> None:
        """Ask for the stream to end: iteration returns within 0.1 s."""
        self._stop.set()

    def stop_on(self, request: StopRequest) -> None:
        """End iteration within 0.1 s once ``request.is_set()``, even while no frame arrives.

        The run loop checks its stop flag only between frames, and a stalled stream delivers none.
        """
        self._stop_request = request

    def __iter__(self) -> Iterator[SourceItem]:
        reported = 0
        while True:
            with self._cond:
                while not self._buf and not self._ended and not self._stopping():
                    self._cond.wait(timeout=0.1)
                if not self._buf or self._stopping():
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
        """Stop the capture thread, which releases the device as it ends.

        Waits at most 1 s: a stalled stream can hold a read (or a reopen) for its whole timeout,
        and a stopping run must not wait for that; the thread releases the device when it returns.
        """
        self._stop.set()
        self._thread.join(timeout=1.0)
        if self._thread.is_alive():
            log.debug("%s: capture thread still busy at close; it releases the device itself", self._spec)
