"""Tracking stage: BYTE association + Kalman filter with homography-warped predictions."""

from perception.tracking.byte import ByteTracker
from perception.tracking.config import TrackerConfig

__all__ = ["ByteTracker", "TrackerConfig"]
