"""Run a sink on its own thread so a slow consumer never stalls the pipeline."""

from __future__ import annotations

import errno
import logging
import threading
from collections import deque
from typing import Literal

from app.sinks.base import RunContext, Sink
from perception.types import FrameResult

log = logging.getLogger(__name__)

# Errors after which writing on is pointless (the disk is full, gone or read-only): stop this sink.
_FATAL_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EIO}


class AsyncSink:
    """Wraps ``inner``: ``write`` enqueues and returns at once, a worker thread calls ``inner.write``.

    The queue holds at most ``maxsize`` results. With ``policy="drop_oldest"`` (network sinks,
    live sources) a full queue discards its oldest result and counts it in ``dropped``; with
    ``policy="block"`` (file outputs of an offline run, which must be complete) ``write`` waits for
    room instead. An exception in ``inner.write`` is logged once and counted in ``errors``; it
    never reaches the pipeline. ``first_error`` describes the first failure (a write or the
    close), for the run summary. ``close`` drains what is queued (up to ``close_timeout_s``), then
    closes ``inner``.
    """

    def __init__(
        self,
        inner: Sink,
        maxsize: int = 64,
        policy: Literal["drop_oldest", "block"] = "drop_oldest",
        close_timeout_s: float = 30.0,
    ) -> None:
        if maxsize < 1:
            raise ValueError("maxsize must be >= 1")
        self.inner = inner
        self.name = inner.name
        self.policy = policy
        self.dropped = 0
        self.errors = 0
        self.first_error: str | None = None
        self.stopped: dict[str, str] | None = None  # {"error", "path"} once a fatal OSError stopped it
        self._maxsize = maxsize
        self._q: deque[FrameResult] = deque()
        self._cond = threading.Condition()
        self._closing = False
        self._close_timeout = close_timeout_s
        self._thread: threading.Thread | None = None

    def open(self, ctx: RunContext) -> None:
        """Open ``inner`` (in the caller's thread, so open errors surface) and start the worker."""
        self.inner.open(ctx)
        self._thread = threading.Thread(target=self._work, name=f"sink:{self.name}", daemon=True)
        self._thread.start()

    def write(self, result: FrameResult) -> None:
        with self._cond:
            if self.policy == "block":
                while len(self._q) >= self._maxsize and not self._closing:
                    self._cond.wait(timeout=0.1)
            elif len(self._q) >= self._maxsize:
                self._q.popleft()
                self.dropped += 1
            self._q.append(result)
            self._cond.notify_all()

    def _work(self) -> None:
        while True:
            with self._cond:
                while not self._q and not self._closing:
                    self._cond.wait(timeout=0.1)
                if not self._q:
                    return
                item = self._q.popleft()
                self._cond.notify_all()
            if self.stopped is not None:
                self.dropped += 1
                continue
            try:
                self.inner.write(item)
            except Exception as exc:  # a broken sink must not take the pipeline down
                if self._record("write", exc):
                    log.warning("sink %s: %s; further failures are only counted", self.name, self.first_error)
                if isinstance(exc, OSError) and exc.errno in _FATAL_ERRNOS:
                    self._stop_on(exc)

    def _stop_on(self, exc: OSError) -> None:
        """Stop writing to ``inner`` for the rest of the run, naming the sink and its file."""
        path = (
            exc.filename
            or getattr(self.inner, "path", None)
            or ", ".join(str(p) for p in getattr(self.inner, "paths", []))
        )
        self.stopped = {"error": exc.strerror or str(exc), "path": str(path) if path else ""}
        log.error(
            "sink %s stopped: %s writing %s; the other outputs go on",
            self.name,
            self.stopped["error"],
            self.stopped["path"] or "?",
        )

    def _record(self, what: str, exc: Exception) -> bool:
        """Count a failure; True for the first one, which ``first_error`` describes."""
        self.errors += 1
        if self.first_error is None:
            self.first_error = f"{what} failed ({type(exc).__name__}: {exc})"
            return True
        return False

    def close(self) -> None:
        """Drain the queue, stop the worker, close ``inner``; what is queued at the timeout is dropped."""
        with self._cond:
            self._closing = True
            self._cond.notify_all()
        if self._thread is not None:
            self._thread.join(timeout=self._close_timeout)
            if self._thread.is_alive():
                with self._cond:
                    self.dropped += len(self._q)
                    self._q.clear()
                log.warning("sink %s: did not drain within %.0f s", self.name, self._close_timeout)
                self._thread.join(timeout=5.0)
        try:
            self.inner.close()
        except Exception as exc:
            self._record("close", exc)  # in the summary too, not only in the caller's log
            raise
