"""Crash-tolerant video files: fragmented MP4 (or MKV) written with PyAV.

A plain MP4 is only playable once its index (moov) is written at the end: after SIGKILL or a full
disk the whole video was lost. ``movflags=frag_keyframe+empty_moov`` writes an empty index first
and then a self-contained fragment at every keyframe, and each packet is flushed to the OS at once
(``flush_packets``), so after a kill everything up to the last fragment plays. Keyframes come every
half second, which bounds what a kill can lose.
"""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import numpy as np

# config fourcc (OpenCV-style) -> FFmpeg encoder
_CODECS = {"mp4v": "mpeg4", "fmp4": "mpeg4", "xvid": "mpeg4", "divx": "mpeg4", "avc1": "libx264",
           "h264": "libx264", "x264": "libx264", "mjpg": "mjpeg"}  # fmt: skip
_FRAGMENTED = {".mp4", ".m4v", ".mov"}
CRASH_TOLERANT_EXTENSIONS = (*_FRAGMENTED, ".mkv")  # written by PyAV; .avi stays with OpenCV
KEYFRAME_INTERVAL_S = 0.5


def encoder_for(fourcc: str) -> str | None:
    """The FFmpeg encoder for an OpenCV fourcc, or None when PyAV should not write it."""
    return _CODECS.get(fourcc.strip().lower())


class FragmentedVideoWriter:
    """``write(bgr image)`` appends a frame; ``close()`` finishes the file. Sizes are cropped even."""

    def __init__(self, path: Path, fourcc: str, fps: float, width: int, height: int) -> None:
        import av

        codec = encoder_for(fourcc)
        if codec is None:
            raise ValueError(f"no PyAV encoder for fourcc {fourcc!r}")
        opts = {"flush_packets": "1"}
        if path.suffix.lower() in _FRAGMENTED:
            opts["movflags"] = "frag_keyframe+empty_moov+default_base_moof"
        self._container = av.open(str(path), mode="w", container_options=opts)
        rate = Fraction(fps).limit_denominator(1001)
        self.width, self.height = width - width % 2, height - height % 2
        st = self._container.add_stream(codec, rate=rate)
        st.width, st.height = self.width, self.height
        st.pix_fmt = "yuvj420p" if codec == "mjpeg" else "yuv420p"
        st.codec_context.gop_size = max(1, round(fps * KEYFRAME_INTERVAL_S))
        st.codec_context.time_base = 1 / rate
        if codec == "mpeg4":
            st.bit_rate = int(max(4e5, 0.2 * self.width * self.height * float(rate)))
        self._stream = st
        self._pts = 0

    def write(self, img: np.ndarray) -> None:
        """Encode one BGR frame (cropped to the even size the encoder needs)."""
        import av

        frame = av.VideoFrame.from_ndarray(
            np.ascontiguousarray(img[: self.height, : self.width]), format="bgr24"
        )
        frame.pts = self._pts
        self._pts += 1
        for pkt in self._stream.encode(frame):
            self._container.mux(pkt)

    def close(self) -> None:
        """Flush the encoder and close the file (idempotent)."""
        if self._container is None:
            return
        try:
            for pkt in self._stream.encode(None):
                self._container.mux(pkt)
        finally:
            self._container.close()
            self._container = None
