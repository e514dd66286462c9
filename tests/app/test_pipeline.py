"""The pipeline: each detection's appearance reaches the tracker when it uses it, and ego-motion on its
worker thread beside the detector (the results' equality is in test_pipeline_overlap.py)."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from app.config import load_app_config
from app.runtime.build import build_pipeline
from app.runtime.pipeline import Pipeline
from perception.tracking import ByteTracker
from perception.tracking.appearance import box_contrast
from perception.types import CameraIntrinsics, Detection, Frame, Homography


class _Still:
    def update(self, frame, attitude, exclude_boxes=None):
        return Homography.identity()


class _OneBox:
    def detect(self, frame):
        return [Detection(np.array([40.0, 40.0, 48.0, 46.0]), 0.9)]


class _Seen:
    def __init__(self):
        self.dets = []

    def update(self, dets, H, timestamp, image_size=None):  # noqa: N803
        self.dets = list(dets)
        return []


class _Pass:
    def update(self, frame, tracks):
        return tracks

    def annotate(self, track, frame, attitude, position):
        return track


def _frame() -> Frame:
    img = np.full((100, 100, 3), 200, np.uint8)
    img[40:46, 40:48] = 30
    return Frame(img, 0.0, 0, "rgb", CameraIntrinsics.from_hfov(100, 100, 1.0))


def test_detections_reach_the_tracker_with_their_contrast_only_when_asked():
    seen = _Seen()
    Pipeline(_Still(), _OneBox(), seen, _Pass(), _Pass(), appearance=box_contrast).process(_frame())
    assert np.all(seen.dets[0].embedding < -0.5)
    Pipeline(_Still(), _OneBox(), seen, _Pass(), _Pass()).process(_frame())
    assert seen.dets[0].embedding is None


def test_the_built_pipeline_measures_appearance_as_the_tracker_config_says():
    cfg = load_app_config()
    assert cfg.tracker.reentry.appearance_weight > 0
    p = build_pipeline(cfg, "rgb")
    assert p.appearance is box_contrast and isinstance(p.tracker, ByteTracker)
    off = cfg.model_copy(
        update={
            "tracker": cfg.tracker.model_copy(
                update={"reentry": cfg.tracker.reentry.model_copy(update={"appearance_weight": 0.0})}
            )
        }
    )
    assert build_pipeline(off, "rgb").appearance is None


class _ThreadRecordingEgo:
    def __init__(self, fail: bool = False):
        self.threads: list[str] = []
        self.fail = fail

    def update(self, frame, attitude, exclude_boxes=None):
        self.threads.append(threading.current_thread().name)
        if self.fail:
            raise RuntimeError("flow failed")
        return Homography.identity()


def test_overlap_runs_ego_motion_on_one_worker_thread_and_close_stops_it():
    ego = _ThreadRecordingEgo()
    p = Pipeline(ego, _OneBox(), _Seen(), _Pass(), _Pass(), overlap_egomotion=True)
    for _ in range(3):
        r = p.process(_frame())
        assert set(r.timings_ms) >= {"egomotion", "detect", "total"}
    assert len(set(ego.threads)) == 1 and ego.threads[0] != threading.current_thread().name
    p.close()
    assert not any(t.name.startswith("egomotion") for t in threading.enumerate())
    Pipeline(ego, _OneBox(), _Seen(), _Pass(), _Pass()).process(_frame())
    assert ego.threads[-1] == threading.current_thread().name


def test_an_ego_motion_failure_on_the_worker_reaches_the_caller():
    ego = _ThreadRecordingEgo(fail=True)
    p = Pipeline(ego, _OneBox(), _Seen(), _Pass(), _Pass(), overlap_egomotion=True)
    with pytest.raises(RuntimeError, match="flow failed"):
        p.process(_frame())
    p.close()
