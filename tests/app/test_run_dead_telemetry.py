"""A telemetry stream that dies mid-run: the ego-motion stage goes on with optical flow alone."""

from __future__ import annotations

import math

import cv2
import numpy as np

from app.config import load_app_config
from app.runtime.pipeline import Pipeline
from app.runtime.session import run_session
from perception.egomotion import EgoMotionEstimator
from perception.egomotion.synthetic import textured_background

HEADER = "t,roll,pitch,yaw,rollspeed,pitchspeed,yawspeed,gq_w,gq_x,gq_y,gq_z,lat,lon,alt,vn,ve,vd\n"
W, H, FPS, HFOV = 160, 120, 25.0, 0.6
PAN_PX = 2.0  # background shift per frame


class Recorded:
    """The real estimator, keeping each frame's homography."""

    def __init__(self, inner):
        self.inner, self.out = inner, []

    def update(self, frame, attitude, exclude_boxes=None):
        h = self.inner.update(frame, attitude, exclude_boxes)
        self.out.append(h)
        return h


class NoDetections:
    def detect(self, frame):
        return []


class NoTracks:
    def update(self, *args):
        return []

    def annotate(self, track, *args):
        return track


def test_a_telemetry_stream_that_dies_mid_run_falls_back_to_flow(tmp_path):
    f = (W / 2) / math.tan(HFOV / 2)
    yaw_rate = PAN_PX * FPS / f  # rad/s that moves the scene PAN_PX per frame at the centre
    canvas = textured_background(np.random.default_rng(3), W + 200, H)
    video = tmp_path / "pan.avi"
    w = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), FPS, (W, H))
    for k in range(60):
        x0 = int(round(PAN_PX * k))  # a yaw to the right moves the scene left
        w.write(cv2.cvtColor(canvas[:, x0 : x0 + W], cv2.COLOR_GRAY2BGR))
    w.release()
    # Telemetry at 100 Hz for the first 1.2 s (30 frames) only: the stream dies.
    rows = [
        f"{k / 100:.2f},0,0,{yaw_rate * k / 100:.6f},0,0,{yaw_rate:.6f},1,0,0,0,,,,,,\n" for k in range(121)
    ]
    csv = tmp_path / "telemetry.csv"
    csv.write_text(HEADER + "".join(rows))
    cfg = load_app_config(
        overrides={
            "source": {"spec": str(video), "telemetry": str(csv), "hfov_rad": HFOV},
            "runtime": {"progress": False},
        }
    )
    ego = Recorded(EgoMotionEstimator(cfg.egomotion))
    pipeline = Pipeline(ego, NoDetections(), NoTracks(), NoTracks(), NoTracks())
    summary = run_session(cfg, tmp_path / "run", pipeline=pipeline)
    assert summary["frames"] == 60
    cues = summary["cues_used"]
    # With the stream alive the IMU seeds the flow; once its newest sample is older than
    # runtime.attitude_max_age_s the frames run on flow alone, never on a stale rotation.
    # Samples end at 1.2 s and are used up to 0.2 s after: frames 1-35 (t <= 1.4 s) have attitude.
    assert set(cues) == {"identity", "imu+flow", "flow"} and cues["identity"] == 1  # the first frame
    assert 33 <= cues["imu+flow"] <= 35
    assert cues["flow"] == summary["frames_without_attitude"] == 59 - cues["imu+flow"]
    # and the flow alone still measures the pan: the scene moves PAN_PX to the left per frame
    flow_dx = [h.matrix[0, 2] for h in ego.out if h.source == "flow"]
    assert len(flow_dx) == cues["flow"] and np.allclose(flow_dx, -PAN_PX, atol=0.3)
