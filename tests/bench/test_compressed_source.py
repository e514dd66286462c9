"""``bench real --jpeg-quality``'s source: frames come through a real JPEG codec, everything else as is."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.sources.base import SourceInfo, SourceItem
from app.sources.memory import MemorySource
from bench.compressed_source import H264Source, JpegSource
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


def _scene(n: int) -> list[np.ndarray]:
    """A moving bright square on a textured sky: a stream's bitrate keeps it, a starved one smears it."""
    sky = np.tile(np.linspace(90, 200, 48)[:, None, None], (1, 64, 3))
    noise = np.random.default_rng(1).normal(0, 25, (48, 64, 1))  # grey texture: no chroma to subsample
    sky = np.clip(sky + noise, 0, 255).astype(np.uint8)
    out = []
    for i in range(n):
        im = sky.copy()
        cv2.rectangle(im, (10 + i, 20), (18 + i, 26), (250, 250, 250), -1)
        out.append(im)
    return out


def test_h264_frames_are_decoded_by_a_real_decoder_close_to_the_input_and_a_low_bitrate_degrades_them():
    images = _scene(20)
    good = list(H264Source(_source(images), 4000))
    poor = list(H264Source(_source(images), 1))
    assert [it.frame.seq for it in good] == list(range(20))
    err_good = np.mean(
        [np.abs(it.frame.image.astype(int) - im).mean() for it, im in zip(good, images, strict=True)]
    )
    err_poor = np.mean(
        [np.abs(it.frame.image.astype(int) - im).mean() for it, im in zip(poor, images, strict=True)]
    )
    assert all(it.frame.image.shape == im.shape for it, im in zip(good, images, strict=True))
    assert err_good < 2.0 < 10.0 < err_poor  # close at a stream's bitrate, smeared when starved


def test_h264_keeps_a_grey_frame_grey_and_an_odd_size():
    grey = np.tile(np.linspace(0, 255, 63, dtype=np.uint8), (47, 1))
    (item,) = list(H264Source(_source([grey]), 2000))
    assert item.frame.image.shape == (47, 63)
    assert np.abs(item.frame.image.astype(int) - grey).mean() < 4.0
    with pytest.raises(ValueError, match="bitrate"):
        H264Source(_source([grey]), 0)
