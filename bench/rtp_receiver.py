"""A ground-station stand-in for the RTP/UDP H.264 stream: PyAV (FFmpeg) decoding an SDP on loopback.

Used by the stream tests and ``eyeinsky bench stream``. It binds the port the way QGC's
``udpsrc`` does, decodes every frame and keeps (pts, arrival time, picture).
"""

from __future__ import annotations

import socket
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import av
import numpy as np

from app.sinks.rtp_sender import sdp_text


@dataclass
class Decoded:
    """One decoded picture."""

    pts: int  # 90 kHz ticks as the sender stamped them
    t_recv: float  # time.perf_counter() when the decoder returned it
    width: int
    height: int
    image: np.ndarray | None  # BGR, when ``keep_images``


def free_rtp_port(host: str = "127.0.0.1") -> int:
    """An even UDP port with the next one (RTCP) free too, as RTP receivers expect."""
    for _ in range(200):
        a = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        a.bind((host, 0))
        port = a.getsockname()[1]
        if port % 2 or port >= 65535:
            a.close()
            continue
        b = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            b.bind((host, port + 1))
        except OSError:
            continue
        finally:
            a.close()
            b.close()
        return port
    raise OSError("no free UDP port pair on " + host)


def _port_taken(host: str, port: int) -> bool:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.bind((host, port))
    except OSError:
        return True
    finally:
        s.close()
    return False


class RtpReceiver:
    """Decodes the stream on ``host:port`` on a thread until ``stop`` or ``idle_timeout_s`` without data.

    ``uri`` may be what VIDEO_STREAM_INFORMATION advertises for RTP/UDP: a bare port (QGC's
    convention) or ``udp://HOST:PORT``.
    """

    def __init__(
        self,
        uri: str | int,
        host: str = "127.0.0.1",
        keep_images: bool = True,
        idle_timeout_s: float = 3.0,
    ) -> None:
        u = str(uri)
        if u.startswith("udp://"):
            h, _, p = u[len("udp://") :].rpartition(":")
            host = host if h in ("", "0.0.0.0") else h
            u = p
        self.host, self.port = host, int(u)
        self.keep_images = keep_images
        self.idle_timeout_s = idle_timeout_s
        self.frames: list[Decoded] = []
        self.error: str | None = None
        self._stop = threading.Event()
        self._dir = tempfile.TemporaryDirectory(prefix="eis-rtp-")
        self.sdp_path = Path(self._dir.name) / "stream.sdp"
        self.sdp_path.write_text(sdp_text(host, self.port))
        self._thread = threading.Thread(target=self._run, name="rtp-receiver", daemon=True)

    def start(self, ready_timeout_s: float = 5.0) -> RtpReceiver:
        """Start decoding; returns once the port is bound (so nothing the sender sends is lost)."""
        self._thread.start()
        end = time.monotonic() + ready_timeout_s
        while time.monotonic() < end and not _port_taken(self.host, self.port):
            time.sleep(0.01)
        return self

    def _run(self) -> None:
        t = self.idle_timeout_s
        try:
            c = av.open(
                str(self.sdp_path),
                format="sdp",
                options={
                    "protocol_whitelist": "file,udp,rtp",
                    "buffer_size": str(4 << 20),
                    "reorder_queue_size": "0",
                    "probesize": "32768",
                    "analyzeduration": "0",
                },
                timeout=(max(t, 10.0), t),
            )
        except Exception as exc:  # surfaced to the caller through .error
            self.error = f"open: {type(exc).__name__}: {exc}"
            return
        try:
            # One decoding thread: FFmpeg's frame threading holds a frame per extra thread, latency
            # a ground station would not have (QGC's decoder returns each picture as it completes).
            vctx = c.streams.video[0].codec_context
            vctx.thread_count = 1
            vctx.thread_type = "SLICE"
            for frame in c.decode(video=0):
                img = frame.to_ndarray(format="bgr24") if self.keep_images else None
                self.frames.append(
                    Decoded(int(frame.pts or 0), time.perf_counter(), frame.width, frame.height, img)
                )
                if self._stop.is_set():
                    break
        except av.error.ExitError:
            pass  # the read timeout: the sender went quiet
        except Exception as exc:
            if not self._stop.is_set():
                self.error = f"decode: {type(exc).__name__}: {exc}"
        finally:
            c.close()

    def stop(self, timeout: float = 10.0) -> list[Decoded]:
        """Stop after the current frame (or the idle timeout) and return what was decoded."""
        self._stop.set()
        self._thread.join(timeout)
        self._dir.cleanup()
        return self.frames

    def wait_idle(self, timeout: float = 20.0) -> list[Decoded]:
        """Wait until the sender stops (no data for ``idle_timeout_s``) and return what was decoded."""
        self._thread.join(timeout)
        return self.stop()


class MarkerBitReceiver:
    """A receiver that completes each picture on the RTP marker bit, as GStreamer's rtph264depay does.

    FFmpeg's RTP demuxer (:class:`RtpReceiver`) hands an access unit to the decoder only when the
    next one starts, a frame period late; QGC's GStreamer pipeline does not wait. This depayloader
    (RFC 6184 single NAL, STAP-A, FU-A) measures what QGC would see. Bench use only: the runtime
    sends with FFmpeg's muxer and is tested against FFmpeg's demuxer.
    """

    def __init__(self, port: int, host: str = "127.0.0.1", idle_timeout_s: float = 2.0) -> None:
        self.host, self.port, self.idle_timeout_s = host, int(port), idle_timeout_s
        self.frames: list[Decoded] = []
        self.error: str | None = None
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        self._sock.bind((host, self.port))
        self._sock.settimeout(0.2)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="rtp-marker-receiver", daemon=True)

    def start(self) -> MarkerBitReceiver:
        self._thread.start()
        return self

    def _run(self) -> None:
        codec = av.CodecContext.create("h264", "r")
        codec.thread_count = 1
        au, ts0, last = bytearray(), None, time.monotonic()
        sc = b"\x00\x00\x00\x01"
        try:
            while not self._stop.is_set():
                try:
                    data = self._sock.recv(65536)
                except TimeoutError:
                    if time.monotonic() - last > self.idle_timeout_s and self.frames:
                        break
                    continue
                last = time.monotonic()
                if len(data) < 13:
                    continue
                cc, ext, marker = data[0] & 0x0F, data[0] & 0x10, data[1] & 0x80
                ts = int.from_bytes(data[4:8], "big")
                i = 12 + 4 * cc
                if ext:
                    i += 4 + 4 * int.from_bytes(data[i + 2 : i + 4], "big")
                p = data[i:]
                kind = p[0] & 0x1F
                if 1 <= kind <= 23:
                    au += sc + p
                elif kind == 24:  # STAP-A: 16-bit sizes, then NAL units
                    j = 1
                    while j + 2 <= len(p):
                        n = int.from_bytes(p[j : j + 2], "big")
                        au += sc + p[j + 2 : j + 2 + n]
                        j += 2 + n
                elif kind == 28:  # FU-A
                    if p[1] & 0x80:
                        au += sc + bytes([(p[0] & 0xE0) | (p[1] & 0x1F)])
                    au += p[2:]
                if marker and au:
                    ts0 = ts if ts0 is None else ts0
                    for frame in codec.decode(av.Packet(bytes(au))):
                        self.frames.append(
                            Decoded(
                                (ts - ts0) & 0xFFFFFFFF, time.perf_counter(), frame.width, frame.height, None
                            )
                        )
                    au = bytearray()
        except Exception as exc:
            self.error = f"{type(exc).__name__}: {exc}"
        finally:
            self._sock.close()

    def wait_idle(self, timeout: float = 20.0) -> list[Decoded]:
        """Wait until the sender goes quiet and return what was decoded."""
        self._thread.join(timeout)
        self._stop.set()
        self._thread.join(2)
        return self.frames
