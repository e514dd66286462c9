"""H.264 encoding of annotated BGR frames with PyAV's bundled libx264, tuned for live viewing.

Annex B output with SPS/PPS in front of every keyframe (no global header), so a receiver that
joins mid-stream, or a Foxglove panel that seeks, can start at the next keyframe. ``ultrafast`` +
``zerolatency``: no B-frames, no lookahead, one packet out per frame in.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass
from fractions import Fraction

import av
import cv2
import numpy as np

# RTP's clock for video; every pts this module produces is in these units.
CLOCK_HZ = 90_000
TIME_BASE = Fraction(1, CLOCK_HZ)


@dataclass(frozen=True)
class EncoderSettings:
    """What the encoder is asked for (the config's stream section fills it)."""

    fps: float = 30.0
    bitrate_kbps: int = 2000
    keyframe_interval_s: float = 1.0
    preset: str = "ultrafast"
    threads: int = 1  # encoding shares the cores with the pipeline: one thread, not all of them


@dataclass(frozen=True)
class EncodedFrame:
    """One frame's H.264 access unit (Annex B) and what a consumer needs to know about it."""

    data: bytes
    pts: int  # 90 kHz ticks
    keyframe: bool
    width: int  # the coded size (even)
    height: int
    encode_ms: float


def even_size(width: int, height: int) -> tuple[int, int]:
    """The smallest even size holding ``width`` x ``height`` (yuv420p needs both even)."""
    return width + (width & 1), height + (height & 1)


def pad_to_even(img: np.ndarray) -> np.ndarray:
    """``img`` padded by one replicated column/row where its width/height is odd (boxes keep their pixels)."""
    h, w = img.shape[:2]
    if not (w & 1 or h & 1):
        return img
    return cv2.copyMakeBorder(img, 0, h & 1, 0, w & 1, cv2.BORDER_REPLICATE)


class H264Encoder:
    """Encodes BGR frames; a new frame size restarts the encoder, whose first frame is a keyframe.

    ``encode`` returns the access units that came out (zero or one with these settings). ``restarts``
    counts size changes. Errors from libx264 propagate (the caller decides whether the stream goes
    on without video).
    """

    def __init__(self, settings: EncoderSettings) -> None:
        self.settings = settings
        self._ctx: av.CodecContext | None = None
        self._size: tuple[int, int] | None = None
        self.restarts = 0
        self.frames = 0

    @property
    def size(self) -> tuple[int, int] | None:
        """The coded (even) size of the running encoder; None before the first frame."""
        return self._size

    def _open(self, width: int, height: int) -> None:
        s = self.settings
        fps = s.fps if s.fps > 0 else 30.0
        gop = max(1, round(fps * s.keyframe_interval_s))
        ctx = av.CodecContext.create("libx264", "w")
        ctx.width, ctx.height = width, height
        ctx.pix_fmt = "yuv420p"
        ctx.time_base = TIME_BASE
        ctx.framerate = Fraction(fps).limit_denominator(1001)
        ctx.bit_rate = int(s.bitrate_kbps) * 1000
        ctx.gop_size = gop
        ctx.thread_count = max(1, int(s.threads))
        # repeat-headers: SPS/PPS before every IDR; keyint/min-keyint pin the keyframe cadence
        # (scenecut off, so a pan does not insert extra ones); vbv caps each frame's burst.
        vbv = max(1, int(s.bitrate_kbps))
        ctx.options = {
            "preset": s.preset,
            "tune": "zerolatency",
            "x264-params": (
                f"repeat-headers=1:keyint={gop}:min-keyint={gop}:scenecut=0:"
                f"vbv-maxrate={vbv}:vbv-bufsize={vbv}"
            ),
        }
        ctx.open()
        if self._ctx is not None:
            self.restarts += 1
        self._ctx, self._size = ctx, (width, height)

    def encode(self, bgr: np.ndarray, pts: int) -> list[EncodedFrame]:
        """Encode one BGR frame at ``pts`` (90 kHz ticks, increasing); odd sizes are padded to even."""
        t0 = time.perf_counter()
        img = pad_to_even(np.ascontiguousarray(bgr))
        h, w = img.shape[:2]
        if self._size != (w, h):
            self._flush_quietly()
            self._open(w, h)
        # OpenCV's SIMD conversion: 2.5x faster than swscale's here, same BT.601 limited range.
        frame = av.VideoFrame.from_ndarray(cv2.cvtColor(img, cv2.COLOR_BGR2YUV_I420), format="yuv420p")
        frame.pts = int(pts)
        frame.time_base = TIME_BASE
        packets = self._ctx.encode(frame)
        ms = (time.perf_counter() - t0) * 1000.0
        self.frames += 1
        return [
            EncodedFrame(bytes(p), int(p.pts if p.pts is not None else pts), bool(p.is_keyframe), w, h, ms)
            for p in packets
        ]

    def _flush_quietly(self) -> None:
        if self._ctx is None:
            return
        with contextlib.suppress(av.error.FFmpegError):
            self._ctx.encode(None)  # zerolatency holds nothing back; this only closes it

    def close(self) -> None:
        """Release the encoder."""
        self._flush_quietly()
        self._ctx = None
