"""The pipeline hands the tracker each detection's appearance when the tracker uses it."""

from __future__ import annotations

import numpy as np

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
