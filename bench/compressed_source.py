"""Frame sources seen through a codec, as a camera's stream delivers them: JPEG (an MJPEG camera) and
live-stream H.264 (RTP/RTSP) at a bitrate; ``bench real --jpeg-quality Q`` / ``--h264-kbps K`` measure
how the models hold up on such frames."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace

import cv2
import numpy as np

from app.sources.base import FrameSource, SourceItem


class _Wrapped:
    """A source that yields ``source``'s items with other images: its info, warnings and close are the
    wrapped source's."""

    def __init__(self, source: FrameSource) -> None:
        self._source = source
        self.info = source.info
        self.warnings = source.warnings

    def close(self) -> None:
        self._source.close()


class JpegSource(_Wrapped):
    """Wraps ``source``: every frame's image is JPEG-encoded at ``quality`` (1-100) and decoded again."""

    def __init__(self, source: FrameSource, quality: int) -> None:
        if not 1 <= quality <= 100:
            raise ValueError(f"JPEG quality must be 1-100, got {quality}")
        super().__init__(source)
        self.quality = quality

    def __iter__(self) -> Iterator[SourceItem]:
        params = [cv2.IMWRITE_JPEG_QUALITY, self.quality]
        for item in self._source:
            ok, buf = cv2.imencode(".jpg", item.frame.image, params)
            if not ok:  # an image OpenCV cannot encode goes through as it is
                yield item
                continue
            image = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
            yield replace(item, frame=replace(item.frame, image=image))


class H264Source(_Wrapped):
    """Wraps ``source``: every frame goes through a live-stream H.264 encoder (the stream sink's:
    libx264 ultrafast / zerolatency, one keyframe a second) at ``bitrate_kbps`` and a decoder, as a
    camera streaming RTP/RTSP delivers it."""

    def __init__(self, source: FrameSource, bitrate_kbps: int) -> None:
        if bitrate_kbps < 1:
            raise ValueError(f"H.264 bitrate must be at least 1 kbit/s, got {bitrate_kbps}")
        super().__init__(source)
        self.bitrate_kbps = bitrate_kbps

    def __iter__(self) -> Iterator[SourceItem]:
        import av

        from app.sinks.h264 import CLOCK_HZ, EncoderSettings, H264Encoder

        fps = self.info.fps if self.info.fps and self.info.fps > 0 else 30.0
        encoder = H264Encoder(EncoderSettings(fps=fps, bitrate_kbps=self.bitrate_kbps))
        decoder = av.CodecContext.create("h264", "r")
        try:
            for n, item in enumerate(self._source):
                img = item.frame.image
                grey = img.ndim == 2
                h, w = img.shape[:2]
                units = encoder.encode(
                    cv2.cvtColor(img, cv2.COLOR_GRAY2BGR) if grey else img, round(n * CLOCK_HZ / fps)
                )
                frames = [f for u in units for f in decoder.decode(av.Packet(u.data))]
                if not frames:  # the encoder held the frame back (it does not with zerolatency)
                    yield item
                    continue
                out = frames[-1].to_ndarray(format="bgr24")[:h, :w]
                out = cv2.cvtColor(out, cv2.COLOR_BGR2GRAY) if grey else np.ascontiguousarray(out)
                yield replace(item, frame=replace(item.frame, image=out))
        finally:
            encoder.close()
