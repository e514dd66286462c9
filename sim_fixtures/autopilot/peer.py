"""A small pymavlink peer on one link (a QGC-like ground station, or a stand-in companion) that
keeps what it receives: for tests against the fake autopilot and for ``scripts/sitl_check.sh``."""

from __future__ import annotations

import time

from mavlink_bridge.mav import connect
from mavlink_bridge.mav import mavlink2 as M


class Peer:
    """``url`` is a pymavlink URL (``udpout:127.0.0.1:PORT`` to a fake's ``udpin`` link, ``tcp:...``
    to SITL); it sends one heartbeat at once so that a listening link learns it."""

    def __init__(self, url: str, sysid: int = 255, compid: int = 190, mav_type: int = M.MAV_TYPE_GCS):
        if url.isdigit():  # a bare port: the fake's udpin link on loopback
            url = f"udpout:127.0.0.1:{url}"
        self.conn = connect(url, sysid, compid)
        self.mav_type = mav_type
        self.got: list = []
        self.heartbeat()

    def heartbeat(self) -> None:
        self.conn.mav.heartbeat_send(self.mav_type, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE)

    def pump(self, seconds: float) -> list:
        """Receive for ``seconds`` (heartbeat once a second, as a GCS does); returns all kept so far."""
        end = time.monotonic() + seconds
        next_hb = time.monotonic() + 1.0
        while time.monotonic() < end:
            m = self.conn.recv_match(blocking=True, timeout=0.02)
            if m is not None and m.get_type() != "BAD_DATA":
                self.got.append((time.monotonic(), m))
            if time.monotonic() >= next_hb:
                next_hb += 1.0
                self.heartbeat()
        return self.got

    def of(self, mtype: str, src: tuple[int, int] | None = None) -> list:
        """Kept messages of one type (and source system/component)."""
        return [
            m
            for _, m in self.got
            if m.get_type() == mtype and (src is None or (m.get_srcSystem(), m.get_srcComponent()) == src)
        ]

    def wait(self, mtype: str, timeout: float = 3.0, pred=lambda m: True):
        """The newest kept ``mtype`` that satisfies ``pred``, receiving up to ``timeout`` s for one."""
        end = time.monotonic() + timeout
        while True:
            hit = [m for m in self.of(mtype) if pred(m)]
            if hit:
                return hit[-1]
            if time.monotonic() >= end:
                return None
            self.pump(0.05)

    def command(self, target: tuple[int, int], cmd: int, *params: float, timeout: float = 3.0):
        """COMMAND_LONG and its COMMAND_ACK (None when none came)."""
        p = list(params) + [0.0] * (7 - len(params))
        t0 = time.monotonic()
        self.conn.mav.command_long_send(target[0], target[1], cmd, 0, *p)
        end = t0 + timeout
        while True:  # only an ACK that came after this command
            for t, m in reversed(self.got):
                if t < t0:
                    break
                if m.get_type() == "COMMAND_ACK" and m.command == cmd:
                    return m
            if time.monotonic() >= end:
                return None
            self.pump(0.05)

    def close(self) -> None:
        self.conn.close()
