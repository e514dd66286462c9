"""A frame source seen through JPEG compression, as a camera streaming MJPEG (or a low-bitrate codec)
delivers it: ``bench real --jpeg-quality Q`` measures how the models hold up on such frames."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace

import cv2

from app.sources.base import FrameSource, SourceItem


class JpegSource:
    """Wraps ``source``: every frame's image is JPEG-encoded at ``quality`` (1-100) and decoded again."""

    def __init__(self, source: FrameSource, quality: int) -> None:
        if not 1 <= quality <= 100:
            raise ValueError(f"JPEG quality must be 1-100, got {quality}")
        self._source = source
        self.quality = quality
        self.info = source.info
        self.warnings = source.warnings

    def __iter__(self) -> Iterator[SourceItem]:
        params = [cv2.IMWRITE_JPEG_QUALITY, self.quality]
        for item in self._source:
            ok, buf = cv2.imencode(".jpg", item.frame.image, params)
            if not ok:  # an image OpenCV cannot encode goes through as it is
                yield item
                continue
            image = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
            yield replace(item, frame=replace(item.frame, image=image))

    def close(self) -> None:
        self._source.close()
