"""Send only to trusted UDP peers on a ``udpin:`` link.

pymavlink's UDP server adds every address it receives a datagram from to the set it sends to, so any
sender (a scanner, a flood of garbage) became a peer and got the whole output stream: heartbeats,
targets, camera answers. :class:`PeerGate` takes over the socket's receive: an address only joins the
clients once a message from it passed the bridge's checks (from the vehicle, or an allowed ground
station), via :meth:`PeerGate.trust`.
"""

from __future__ import annotations

import errno
import time

from mavlink_bridge.mav import mavutil

_MAX_PACKET = 65535


class PeerGate:
    """Wraps a pymavlink ``mavudp`` server connection; inert for every other kind of link."""

    def __init__(self, conn) -> None:
        self.active = isinstance(conn, mavutil.mavudp) and bool(getattr(conn, "udp_server", False))
        self.last_addr: tuple | None = None
        self.untrusted_datagrams = 0
        self._conn = conn
        self._trusted: set[tuple] = set()
        if self.active:
            conn.clients.clear()
            conn.recv = self._recv

    def _recv(self, n=None) -> bytes | str:
        conn = self._conn
        try:
            data, addr = conn.port.recvfrom(_MAX_PACKET)
        except OSError as e:
            if e.errno in (errno.EAGAIN, errno.EWOULDBLOCK, errno.ECONNREFUSED):
                return ""
            raise
        self.last_addr = addr
        if addr in self._trusted:
            conn.clients.add(addr)
            conn.clients_last_alive[addr] = time.time()
        else:
            self.untrusted_datagrams += 1
        return data

    def trust(self) -> None:
        """The message just parsed came from a peer we answer: add its address to the clients."""
        addr = self.last_addr
        if not self.active or addr is None or addr in self._trusted:
            return
        if len(self._trusted) >= 16:  # a handful of real peers; never grow without bound
            self._trusted.pop()
        self._trusted.add(addr)
        self._conn.clients.add(addr)
        self._conn.clients_last_alive[addr] = time.time()
