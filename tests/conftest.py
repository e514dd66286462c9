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
