"""Map the autopilot's ``time_boot_ms`` onto the host's monotonic clock.

Two estimates of ``offset = host_monotonic - autopilot_boot_time``:

* TIMESYNC round trips (our request carries ``ts1`` = host monotonic ns, the autopilot answers
  with ``tc1`` = its boot time in ns): ``t_send - tc1 <= offset <= t_recv - tc1``.
* Arrival times of timestamped messages: ``t_recv - time_boot`` is an upper bound of the offset
  (the message cannot arrive before it was sent); the smallest recent value is the fallback
  until a TIMESYNC answer arrives (autopilots without TIMESYNC get transport latency as error),
  and it tightens the TIMESYNC interval afterwards.

The autopilot clock drifts (~135 ppm on SITL), so only recent samples count. A reboot (boot time
going backwards) resets everything.
"""

from __future__ import annotations

import collections
import threading
from dataclasses import dataclass


@dataclass(frozen=True)
class TimesyncSample:
    """One answered TIMESYNC round trip, host monotonic seconds."""

    offset_s: float
    rtt_s: float
    t_host: float


class ClockMapper:
    """Thread-safe autopilot-boot-time to host-monotonic-time mapping."""

    def __init__(self, window: int = 5, arrival_window_s: float = 2.0, max_rtt_s: float = 0.5) -> None:
        """Keep ``window`` TIMESYNC samples and ``arrival_window_s`` of arrival bounds."""
        self._lock = threading.Lock()
        self._window = window
        self._arrival_window_s = arrival_window_s
        self._max_rtt_s = max_rtt_s
        self._ts: collections.deque[TimesyncSample] = collections.deque(maxlen=window)
        self._arrivals: collections.deque[tuple[float, float]] = collections.deque()  # (t_host, offset)
        self._last_boot_s: float | None = None
        self.resets = 0

    def reset(self) -> None:
        """Forget everything (autopilot rebooted or the link was replaced)."""
        with self._lock:
            self._ts.clear()
            self._arrivals.clear()
            self._last_boot_s = None
            self.resets += 1

    def check_reboot(self, boot_s: float) -> bool:
        """Note a boot time seen on the link; True (and reset) when it went back by more than 0.5 s."""
        with self._lock:
            last = self._last_boot_s
            self._last_boot_s = boot_s if last is None else max(last, boot_s)
        if last is not None and boot_s < last - 0.5:
            self.reset()
            with self._lock:
                self._last_boot_s = boot_s
            return True
        return False

    def add_timesync(self, t_send_s: float, t_recv_s: float, tc1_s: float) -> bool:
        """Add one TIMESYNC round trip; False when it is implausible and was dropped."""
        rtt = t_recv_s - t_send_s
        if not (0.0 <= rtt <= self._max_rtt_s) or tc1_s <= 0.0:
            return False
        with self._lock:
            self._ts.append(TimesyncSample(0.5 * (t_send_s + t_recv_s) - tc1_s, rtt, t_recv_s))
        return True

    def observe_arrival(self, boot_s: float, t_recv_s: float) -> None:
        """Record that a message stamped ``boot_s`` arrived at host time ``t_recv_s``."""
        off = t_recv_s - boot_s
        with self._lock:
            q = self._arrivals
            # Monotonic deque of minima: older samples that are not smaller can never win again.
            while q and q[-1][1] >= off:
                q.pop()
            q.append((t_recv_s, off))
            while q and q[0][0] < t_recv_s - self._arrival_window_s:
                q.popleft()

    def offset(self) -> tuple[float, str] | None:
        """Current ``(offset_s, source)`` with source ``"timesync"`` or ``"arrival"``; None if unknown.

        Each round trip bounds the offset: the answer was made after the request left and before it
        came back, so ``t_send - tc1 <= offset <= t_recv - tc1``; every timestamped message adds
        ``offset <= t_recv - time_boot``. The estimate is the middle of the tightest interval; when
        the bounds contradict each other (clock drift, a stale sample) the arrival bound wins.
        """
        with self._lock:
            arr = self._arrivals[0][1] if self._arrivals else None
            if self._ts:
                lo = max(s.offset_s - 0.5 * s.rtt_s for s in self._ts)
                hi = min(s.offset_s + 0.5 * s.rtt_s for s in self._ts)
                if arr is not None:
                    hi = min(hi, arr)
                if lo <= hi:
                    return 0.5 * (lo + hi), "timesync"
                return (arr if arr is not None else hi), "timesync"
            if arr is not None:
                return arr, "arrival"
            return None

    def to_host(self, boot_s: float) -> float | None:
        """Host monotonic time of autopilot boot time ``boot_s``; None before any estimate."""
        o = self.offset()
        return None if o is None else boot_s + o[0]

    def best_rtt_s(self) -> float | None:
        """Shortest recent TIMESYNC round trip."""
        with self._lock:
            return min((s.rtt_s for s in self._ts), default=None)
