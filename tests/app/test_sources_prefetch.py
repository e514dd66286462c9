"""Prefetch reads ahead without changing the stream: same items, same order, errors where they happened."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from app.sources.base import SourceInfo, SourceItem
from app.sources.prefetch import Prefetch
from perception.types import CameraIntrinsics, Frame

K = CameraIntrinsics.from_hfov(8, 8, 0.6)


class Counting:
    def __init__(self, n, fail_at=None):
        self.n, self.fail_at = n, fail_at
        self.info = SourceInfo("counting", "rgb", 30.0, K, live=False, num_frames=n)
        self.warnings = []
        self.closed = False
        self.reader_threads = set()

    def __iter__(self):
        for i in range(self.n):
            self.reader_threads.add(threading.current_thread().name)
            if i == self.fail_at:
                raise OSError("disk read error")
            yield SourceItem(Frame(np.full((8, 8, 3), i, np.uint8), i / 30, i, "rgb", K))

    def close(self):
        self.closed = True


def test_same_items_in_order_read_on_another_thread():
    src = Counting(50)
    p = Prefetch(src, depth=3)
    seqs = [item.frame.seq for item in p]
    p.close()
    assert seqs == list(range(50)) and src.closed
    assert src.reader_threads == {"prefetch"}


def test_source_error_surfaces_after_the_good_items():
    p = Prefetch(Counting(10, fail_at=4))
    got = []
    with pytest.raises(OSError, match="disk read error"):
        for item in p:
            got.append(item.frame.seq)
    p.close()
    assert got == [0, 1, 2, 3]


def test_close_mid_stream_stops_the_reader():
    src = Counting(10_000)
    p = Prefetch(src, depth=2)
    it = iter(p)
    assert next(it).frame.seq == 0
    p.close()
    assert not p._thread.is_alive() and src.closed
