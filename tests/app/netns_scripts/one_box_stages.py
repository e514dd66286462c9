"""The stand-in perception stages the namespace scripts run: one fixed box, confirmed as track 7.

Imported by the scripts beside it (a script's own folder is first on ``sys.path``).
"""

from __future__ import annotations

import numpy as np

from perception.types import Detection, Homography, Track, TrackState


class OneBoxStages:
    """Ego-motion, detector and tracker in one: identity motion, one detection, one confirmed track."""

    def __init__(self, box: tuple[float, float, float, float]) -> None:
        self.box = np.array(box, dtype=float)

    def update(self, *args, **kwargs):
        if len(args) == 4:  # the tracker's update(detections, H, timestamp, image_size)
            return [Track(7, d.box.copy(), d.score, TrackState.CONFIRMED, hits=5) for d in args[0]]
        return Homography.identity()  # the ego-motion's update(frame, attitude)

    def detect(self, frame):
        return [Detection(self.box.copy(), 0.8)]

    def annotate(self, track, *args):
        return track
