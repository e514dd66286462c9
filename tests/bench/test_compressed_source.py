"""``bench real --jpeg-quality``'s source: frames come through a real JPEG codec, everything else as is."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.sources.base import SourceInfo, SourceItem
from app.sources.memory import MemorySource
from bench.compressed_source import JpegSource
from perception.types import CameraIntrinsics, Frame


def _source(images) -> MemorySource:
    K = CameraIntrinsics.from_hfov(64, 48, 0.6)  # noqa: N806
    items = [SourceItem(Frame(im, i / 30, i, "rgb", K), dropped_before=i) for i, im in enumerate(images)]
    return MemorySource(items, SourceInfo("mem", "rgb", 30.0, K, live=False, num_frames=len(items)))


def test_frames_are_what_a_jpeg_decoder_returns_and_the_rest_is_untouched():
    rng = np.random.default_rng(0)
    images = [rng.integers(0, 256, (48, 64, 3), dtype=np.uint8) for _ in range(3)]
    items = list(JpegSource(_source(images), 20))
    assert [it.frame.seq for it in items] == [0, 1, 2] and [it.dropped_before for it in items] == [0, 1, 2]
    for im, it in zip(images, items, strict=True):
        ok, buf = cv2.imencode(".jpg", im, [cv2.IMWRITE_JPEG_QUALITY, 20])
        assert ok and np.array_equal(it.frame.image, cv2.imdecode(buf, cv2.IMREAD_COLOR))
        assert it.frame.image.shape == im.shape and not np.array_equal(it.frame.image, im)  # lossy


def test_a_grey_frame_stays_grey_and_a_high_quality_keeps_a_smooth_picture_close():
    grey = np.tile(np.linspace(0, 255, 64, dtype=np.uint8), (48, 1))
    (item,) = list(JpegSource(_source([grey]), 95))
    assert item.frame.image.shape == (48, 64)
    assert np.abs(item.frame.image.astype(int) - grey).max() <= 3


def test_a_quality_out_of_range_is_refused():
    with pytest.raises(ValueError, match="1-100"):
        JpegSource(_source([np.zeros((48, 64, 3), np.uint8)]), 0)
