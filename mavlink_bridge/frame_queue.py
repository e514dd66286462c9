"""Frames handed from the pipeline thread to the bridge thread: bounded, drop-oldest, never blocks.

The pipeline thread only calls :meth:`FrameQueue.put`; the bridge thread drains the queue on every
loop turn and times each frame (``process_ms``: bridge-thread work, ``write_to_sent_ms``: from the
sink's write to the last message sent).
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from collections.abc import Callable

from mavlink_bridge.targets import FrameSnapshot

log = logging.getLogger(__name__)
_TIMINGS_KEPT = 2000


class FrameQueue:
    """At most ``maxlen`` frames waiting; the oldest is dropped (and counted) to make room."""

    def __init__(self, maxlen: int, counters: collections.Counter[str]) -> None:
        self.counters = counters
        self._lock = threading.Lock()
        self._q: collections.deque[FrameSnapshot] = collections.deque(maxlen=maxlen)
        self.process_ms: collections.deque[float] = collections.deque(maxlen=_TIMINGS_KEPT)
        self.write_to_sent_ms: collections.deque[float] = collections.deque(maxlen=_TIMINGS_KEPT)

    def put(self, snap: FrameSnapshot) -> None:
        """Queue one frame (any thread; never blocks)."""
        with self._lock:
            if len(self._q) == self._q.maxlen:
                self.counters["frames_dropped"] += 1
            self._q.append(snap)
            self.counters["frames_in"] += 1

    def __len__(self) -> int:
        with self._lock:
            return len(self._q)

    def drain(self, ready: Callable[[], bool], emit: Callable[[FrameSnapshot, float], None]) -> None:
        """Send every queued frame with ``emit`` (bridge thread). A frame that cannot be encoded is
        dropped and counted; an OSError (the link itself) propagates so the link is reopened."""
        while True:
            with self._lock:
                if not self._q:
                    return
                snap = self._q.popleft()
            t0 = time.perf_counter()
            if ready():
                try:
                    emit(snap, time.monotonic())
                    self.counters["frames_sent"] += 1
                except OSError:
                    raise  # the link itself failed: reconnect
                except Exception as exc:  # a value no message can carry: drop this frame, not the link
                    self.counters["frame_errors"] += 1
                    if self.counters["frame_errors"] & (self.counters["frame_errors"] - 1) == 0:
                        log.warning(
                            "MAVLink: could not encode a frame's output (%s: %s)", type(exc).__name__, exc
                        )
            else:
                self.counters["frames_unsent"] += 1  # no system id yet (no autopilot heartbeat)
            self.process_ms.append((time.perf_counter() - t0) * 1000.0)
            self.write_to_sent_ms.append((time.monotonic() - snap.t_write) * 1000.0)
