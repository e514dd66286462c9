"""RTP/UDP transport for H.264 access units: FFmpeg's RTP muxer (via PyAV) into our own UDP socket.

FFmpeg packetises (RFC 6184, FU-A fragmentation at ``mtu`` bytes) and flushes one RTP packet per
write; the socket is ours, non-blocking, so a full buffer or an absent receiver drops datagrams
(counted) instead of stalling the encoder, and errors are counted by errno and logged once each
instead of flooding the log.
"""

from __future__ import annotations

import contextlib
import errno
import io
import logging
import socket
from collections import Counter

import av

from app.sinks.h264 import TIME_BASE, EncodedFrame

log = logging.getLogger(__name__)

PAYLOAD_TYPE = 96  # the first dynamic type; what gst rtph264pay and FFmpeg use for H.264


def sdp_text(host: str, port: int, payload_type: int = PAYLOAD_TYPE) -> str:
    """An SDP description of the stream (for ffplay/VLC/PyAV: ``ffplay -protocol_whitelist file,udp,rtp``)."""
    return (
        "v=0\r\n"
        f"o=- 0 0 IN IP4 {host}\r\n"
        "s=eyeinsky annotated video\r\n"
        f"c=IN IP4 {host}\r\n"
        "t=0 0\r\n"
        f"m=video {int(port)} RTP/AVP {payload_type}\r\n"
        f"a=rtpmap:{payload_type} H264/90000\r\n"
        f"a=fmtp:{payload_type} packetization-mode=1\r\n"
    )


class _Datagrams(io.RawIOBase):
    """A write-only file whose every write is one UDP datagram (the RTP muxer flushes per packet)."""

    def __init__(self, sender: RtpSender) -> None:
        self._sender = sender

    def writable(self) -> bool:
        return True

    def write(self, b) -> int:
        self._sender._datagram(bytes(b))
        return len(b)


class RtpSender:
    """Sends :class:`EncodedFrame` s as one RTP session to ``host:port``.

    The session (SSRC, sequence numbers, timestamps) outlives encoder restarts, so a receiver
    sees one continuous stream whose SPS changes at the new keyframe.

    Raises (from ``open``):
        OSError: the address cannot be resolved or no socket can be made.
    """

    def __init__(self, host: str, port: int, fps: float, mtu: int = 1200) -> None:
        self.host, self.port, self.fps, self.mtu = host, int(port), fps, int(mtu)
        self.packets = 0
        self.bytes = 0
        self.dropped_packets = 0
        self.errors: Counter[str] = Counter()
        self._sock: socket.socket | None = None
        self._addr: tuple | None = None
        self._container = None
        self._stream = None

    def open(self, width: int, height: int) -> None:
        """Resolve the destination, make the socket and start the RTP muxer."""
        infos = socket.getaddrinfo(self.host, self.port, type=socket.SOCK_DGRAM)
        family, _, _, _, addr = infos[0]
        sock = socket.socket(family, socket.SOCK_DGRAM)
        sock.setblocking(False)
        with contextlib.suppress(OSError):  # the default buffer still works, with more drops at keyframes
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)
        self._sock, self._addr = sock, addr
        self._container = av.open(
            # No RTCP sender reports: nothing listens for them on the ground (QGC plays bare RTP), and
            # without them a receiver keeps the RTP clock as sent instead of re-anchoring it.
            _Datagrams(self),
            "w",
            format="rtp",
            options={"packetsize": str(self.mtu), "rtpflags": "skip_rtcp"},
        )
        st = self._container.add_stream("h264", rate=round(self.fps) or 30)
        st.width, st.height, st.pix_fmt = width, height, "yuv420p"
        st.time_base = TIME_BASE
        self._stream = st
        self._container.start_encoding()

    def send(self, ef: EncodedFrame) -> None:
        """Packetise and send one access unit."""
        pkt = av.Packet(ef.data)
        pkt.pts = pkt.dts = ef.pts
        pkt.time_base = TIME_BASE
        pkt.is_keyframe = ef.keyframe
        pkt.stream = self._stream
        self._container.mux(pkt)

    def _datagram(self, data: bytes) -> None:
        try:
            self._sock.sendto(data, self._addr)
        except OSError as exc:
            self.dropped_packets += 1
            name = errno.errorcode.get(exc.errno, str(exc.errno)) if exc.errno else type(exc).__name__
            if self.errors[name] == 0 and exc.errno not in (errno.EAGAIN, errno.ENOBUFS):
                log.warning(
                    "stream: sending to %s:%d failed (%s); further ones are counted",
                    self.host,
                    self.port,
                    exc,
                )
            self.errors[name] += 1
            return
        self.packets += 1
        self.bytes += len(data)

    def close(self) -> None:
        """Stop the muxer and close the socket."""
        if self._container is not None:
            with contextlib.suppress(av.error.FFmpegError, OSError):
                self._container.close()
            self._container = None
        if self._sock is not None:
            self._sock.close()
            self._sock = None
