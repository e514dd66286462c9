"""Ego-motion stage: attitude buffering and the frame-to-frame homography (IMU rotation + flow)."""

from perception.egomotion.attitude_buffer import AttitudeBuffer
from perception.egomotion.config import EgoMotionConfig
from perception.egomotion.estimator import EgoMotionEstimator

__all__ = ["AttitudeBuffer", "EgoMotionConfig", "EgoMotionEstimator"]
