"""Fixtures shared across the test tree."""

from __future__ import annotations

import pytest


@pytest.fixture
def manifest_header() -> str:
    """The header line of the real-footage dataset's ``manifest.csv`` (for fake dataset copies)."""
    return (
        "video,sensor,cls,width,height,fps,frames_decoded,frames_with_box,max_boxes_per_frame,"
        "boxes_AIRPLANE,boxes_BIRD,boxes_DRONE,boxes_HELICOPTER,distance_bin,drone_type_or_source\n"
    )


@pytest.fixture(autouse=True)
def _no_stream_by_default(monkeypatch):
    """The live RTP stream is on by default for simulated runs; tests that want it set it explicitly.

    Six test runs share this machine: none may send to the default port 5600 unasked.
    """
    from app.sinks.ground_config import NO_STREAM_ENV

    monkeypatch.setenv(NO_STREAM_ENV, "1")
