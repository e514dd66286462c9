"""A recorded video with ``--telemetry telemetry.csv``: attitude is replayed on the video's clock."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.config import load_app_config
from app.runtime.pipeline import Pipeline
from app.runtime.session import run_session
from perception.types import Homography

HEADER = "t,roll,pitch,yaw,rollspeed,pitchspeed,yawspeed,gq_w,gq_x,gq_y,gq_z,lat,lon,alt,vn,ve,vd\n"


class Spy:
    def __init__(self):
        self.seen = []

    def update(self, frame, attitude, exclude_boxes=None):  # ego-motion role
        self.seen.append((frame.timestamp, attitude))
        return Homography.identity()

    def detect(self, frame):
        return []


class Nothing:
    def update(self, *args):
        return []

    def annotate(self, track, *args):
        return track


def test_telemetry_file_feeds_every_frame(tmp_path):
    video = tmp_path / "clip.avi"
    w = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 25, (64, 48))
    for _ in range(50):
        w.write(np.zeros((48, 64, 3), np.uint8))
    w.release()
    rows = [
        f"{k / 100:.2f},0.0,0.0,{0.2 * k / 100:.5f},0,0,0.2,1,0,0,0,57.7,11.9,120,0,0,0\n" for k in range(250)
    ]
    csv = tmp_path / "telemetry.csv"
    csv.write_text(HEADER + "".join(rows))
    cfg = load_app_config(
        overrides={"source": {"spec": str(video), "telemetry": str(csv)}, "runtime": {"progress": False}}
    )
    spy = Spy()
    summary = run_session(cfg, tmp_path / "run", pipeline=Pipeline(spy, spy, Nothing(), Nothing(), Nothing()))
    assert summary["frames"] == 50 and summary["frames_without_attitude"] == 0
    for i, (t, att) in enumerate(spy.seen):
        assert t == pytest.approx(i / 25)
        assert att.yaw == pytest.approx(0.2 * t, abs=1e-4)  # interpolated at the frame's time
        assert att.gimbal_q == (1.0, 0.0, 0.0, 0.0)
