"""Ego-motion on a worker thread beside the detector gives the sequential pipeline's results."""

from __future__ import annotations

import cv2
import numpy as np

from app.config import load_app_config
from app.runtime.build import build_pipeline
from app.sources.factory import open_source


def _run(overlap: bool, opencv_threads: int, frames: int = 45):
    """Per frame: the homography, the tracks (id, box, class) of sim:T1, a panning camera."""
    runtime = {"overlap_egomotion": overlap, "opencv_threads": opencv_threads}
    cfg = load_app_config(None, {"source": {"spec": "sim:T1", "sim_duration_s": 2.0}, "runtime": runtime})
    source = open_source(cfg.source)
    pipeline = build_pipeline(cfg, source.info.modality)
    assert pipeline.overlap_egomotion is overlap and cv2.getNumThreads() == opencv_threads
    out = []
    try:
        for i, item in enumerate(source):
            if i == frames:
                break
            r = pipeline.process(item.frame, item.attitude, item.position)
            out.append((r.homography.matrix.copy(), [(t.track_id, t.box.copy(), t.label) for t in r.tracks]))
    finally:
        pipeline.close()
        source.close()
    return out


def test_overlapped_single_threaded_opencv_gives_the_same_homographies_and_tracks_as_in_sequence():
    # The defaults (overlap, OpenCV on one thread) against the stages in sequence on OpenCV's pool.
    try:
        seq, ovl = _run(False, 2), _run(True, 1)
    finally:
        cv2.setNumThreads(load_app_config().runtime.opencv_threads)
    assert len(seq) == len(ovl) == 45
    moved = 0
    for (h_s, t_s), (h_o, t_o) in zip(seq, ovl, strict=True):
        np.testing.assert_array_equal(h_s, h_o)
        moved += not np.allclose(h_s, np.eye(3), atol=1e-3)
        assert [(i, c) for i, _, c in t_s] == [(i, c) for i, _, c in t_o]
        for (_, b_s, _), (_, b_o, _) in zip(t_s, t_o, strict=True):
            np.testing.assert_array_equal(b_s, b_o)
    assert moved > 20, "the scenario's camera must move for the comparison to mean anything"
    assert any(t for _, t in seq), "and it must have tracks"


def test_the_default_config_overlaps_ego_motion_with_opencv_on_one_thread():
    cfg = load_app_config()
    assert cfg.runtime.overlap_egomotion and cfg.runtime.opencv_threads == 1
    assert build_pipeline(cfg, "rgb").overlap_egomotion and cv2.getNumThreads() == 1
