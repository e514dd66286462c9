"""Read an offline source ahead on a thread, so decoding/rendering overlaps the pipeline's work."""

from __future__ import annotations

import queue
import threading
from collections.abc import Iterator

from app.sources.base import FrameSource, SourceItem

_END = object()


class Prefetch:
    """Wraps an offline source: a thread pulls up to ``depth`` items ahead; order and content unchanged.

    Exceptions raised by the source's iterator are re-raised in the consumer at the point they
    occurred in the stream. ``close`` stops the reader and closes the wrapped source.
    """

    def __init__(self, source: FrameSource, depth: int = 4) -> None:
        self.source = source
        self.info = source.info
        self.warnings = source.warnings
        self._q: queue.Queue = queue.Queue(maxsize=depth)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def _reader(self) -> None:
        try:
            for item in self.source:
                while not self._stop.is_set():
                    try:
                        self._q.put(item, timeout=0.1)
                        break
                    except queue.Full:
                        continue
                if self._stop.is_set():
                    return
            self._put_final(_END)
        except BaseException as exc:  # handed to the consumer, which re-raises it
            self._put_final(exc)

    def _put_final(self, obj: object) -> None:
        while not self._stop.is_set():
            try:
                self._q.put(obj, timeout=0.1)
                return
            except queue.Full:
                continue

    def __iter__(self) -> Iterator[SourceItem]:
        self._thread = threading.Thread(target=self._reader, name="prefetch", daemon=True)
        self._thread.start()
        while True:
            obj = self._q.get()
            if obj is _END:
                return
            if isinstance(obj, BaseException):
                raise obj
            yield obj

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self.source.close()
