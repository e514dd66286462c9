"""Send only to trusted UDP peers on a ``udpin:`` link.

pymavlink's UDP server adds every address it receives a datagram from to the set it sends to, so any
sender (a scanner, a flood of garbage) became a peer and got the whole output stream: heartbeats,
targets, camera answers. :class:`PeerGate` takes over the socket's receive: an address only joins the
clients once a message from it passed the bridge's checks (from the vehicle, or an allowed ground
station), via :meth:`PeerGate.trust`.

It also parses each datagram on its own. MAVLink over UDP never splits a frame across datagrams,
but pymavlink's parser keeps a partial frame across them: one garbage datagram starting with 0xFD
and a large length byte swallowed the real messages of the datagrams after it, so a garbage flood
starved attitude while the heartbeat count still said the link was up.
"""

from __future__ import annotations

import collections
import errno
import time

from mavlink_bridge.mav import mavlink2, mavutil

_MAX_PACKET = 65535


class PeerGate:
    """Wraps a pymavlink ``mavudp`` server connection; inert for every other kind of link."""

    def __init__(self, conn) -> None:
        self.active = isinstance(conn, mavutil.mavudp) and bool(getattr(conn, "udp_server", False))
        self.last_addr: tuple | None = None
        self.untrusted_datagrams = 0
        self._conn = conn
        self._trusted: set[tuple] = set()
        self._pending: collections.deque = collections.deque()
        if self.active:
            conn.clients.clear()
            conn.recv = self._recv
            conn.recv_msg = self._recv_msg

    def _recv_msg(self):
        """One message: the next of the current datagram's, else those of a new datagram."""
        conn = self._conn
        if not self._pending:
            conn.pre_message()
            data = self._recv()
            if not data:
                return None
            mav = conn.mav
            self._pending.extend(mav.parse_buffer(data) or ())
            # whatever is left is a frame cut short: it ends with its datagram
            mav.buf, mav.buf_index = bytearray(), 0
            mav.expected_length = mavlink2.HEADER_LEN_V1 + 2
            if not self._pending:
                return None
        msg = self._pending.popleft()
        conn.post_message(msg)
        return msg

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
