"""Inputs cut short: a truncated MP4 is read as far as its format allows; a moov-less one says why not."""

from __future__ import annotations

from pathlib import Path

import av
import numpy as np
import pytest

from app.errors import InputError
from app.sources.mp4_boxes import top_level_boxes
from app.sources.video_source import VideoFileSource


def _make(path: Path, movflags: str | None, n: int = 90) -> None:
    c = av.open(str(path), "w", container_options={"movflags": movflags} if movflags else {})
    s = c.add_stream("mpeg4", rate=30)
    s.width, s.height, s.pix_fmt = 64, 48, "yuv420p"
    s.codec_context.gop_size = 15
    rng = np.random.default_rng(0)
    for i in range(n):
        f = av.VideoFrame.from_ndarray(rng.integers(0, 255, (48, 64, 3), dtype=np.uint8), format="bgr24")
        f.pts = i
        for p in s.encode(f):
            c.mux(p)
    for p in s.encode(None):
        c.mux(p)
    c.close()


def _cut(path: Path, share: float = 0.5) -> Path:
    data = path.read_bytes()
    out = path.with_name(f"cut_{path.name}")
    out.write_bytes(data[: int(len(data) * share)])  # what `head -c` leaves
    return out


@pytest.mark.parametrize("movflags", ["faststart", "frag_keyframe+empty_moov+default_base_moof"])
def test_truncated_mp4_with_its_index_first_or_fragmented_reads_as_far_as_it_goes(tmp_path, movflags):
    full = tmp_path / "v.mp4"
    _make(full, movflags)
    src = VideoFileSource(_cut(full))
    n = sum(1 for _ in src)
    src.close()
    assert 30 <= n < 90  # about half of the frames, none invented


def test_moov_less_mp4_gives_a_clear_error(tmp_path):
    full = tmp_path / "v.mp4"
    _make(full, None)  # moov written last, as cameras and OpenCV do
    cut = _cut(full)
    assert "moov" not in top_level_boxes(cut) and "mdat" in top_level_boxes(cut)
    with pytest.raises(InputError, match=r"MP4 without its index \('moov' box\).*cut off"):
        VideoFileSource(cut)
