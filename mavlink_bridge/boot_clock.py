"""Tell an autopilot reboot from spoofed or out-of-order ``time_boot_ms``.

Every timestamp that went back by more than 0.5 s used to count as a reboot: 15 s of spoofed
ATTITUDE gave 802 "reboots", 802 warnings and 11,502 re-sent stream requests, and each reset threw
the clock mapping away. Now a timestamp that goes back (or jumps ahead of the host clock) is only a
*candidate*: the message is rejected and counted, and a reboot is declared when

* SYSTEM_TIME (which the bridge requests at 1 Hz) agrees: its ``time_boot_ms`` went back too, to
  within ``agree_s`` of the candidate's new clock; or
* the new clock alone has been heard for ``quiet_old_s`` with no message on the old clock (a real
  reboot silences the old clock; a spoofer interleaved with the real autopilot never does).

At most one reboot per ``min_interval_s`` is declared, which bounds the re-requests and warnings.
A link loss resets everything anyway (the bridge resyncs on every link-up).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class BootClockWatch:
    """Follows the autopilot's boot clock; :meth:`observe` says what to do with each timestamp."""

    back_tolerance_s: float = 0.5
    ahead_tolerance_s: float = 2.0
    agree_s: float = 2.0
    quiet_old_s: float = 2.0
    min_interval_s: float = 10.0
    _last_boot: float | None = None  # newest boot time accepted
    _last_host: float = 0.0  # host time it arrived
    _cand: tuple[float, float, set[bool]] | None = None  # new clock: (boot - host, first seen, kinds)
    _last_old_host: float = 0.0  # last host time a message on the old clock arrived
    _last_reboot_host: float = -1e18

    def reset(self) -> None:
        """Forget the clock (link came up again)."""
        self._last_boot, self._cand = None, None

    def observe(self, boot_s: float, now: float, system_time: bool = False) -> str:
        """``"ok"`` (use the message), ``"reboot"`` (reset, then use it), ``"time_back"`` or
        ``"time_ahead"`` (reject the message, counted by that name)."""
        last = self._last_boot
        if last is None:
            self._accept(boot_s, now)
            return "ok"
        expected = last + (now - self._last_host)
        if boot_s >= last - self.back_tolerance_s and boot_s <= expected + self.ahead_tolerance_s:
            self._last_old_host = now
            self._accept(max(boot_s, last), now)
            if self._cand is not None and now - self._cand[1] > self.quiet_old_s + self.agree_s:
                self._cand = None  # the old clock goes on: that was not a reboot
            return "ok"
        if boot_s > expected + self.ahead_tolerance_s:
            return "time_ahead"
        off = boot_s - now
        cand = self._cand
        if cand is None or abs(cand[0] - off) > self.agree_s:
            self._cand = cand = (off, now, set())
        cand[2].add(system_time)
        both_kinds = len(cand[2]) == 2  # SYSTEM_TIME and a data message moved to the same new clock
        agrees = both_kinds or now - max(self._last_old_host, cand[1]) >= self.quiet_old_s
        if agrees and now - self._last_reboot_host >= self.min_interval_s:
            self._last_reboot_host = now
            self._cand = None
            self._accept(boot_s, now)
            self._last_old_host = now
            return "reboot"
        return "time_back"

    def _accept(self, boot_s: float, now: float) -> None:
        self._last_boot, self._last_host = boot_s, now
