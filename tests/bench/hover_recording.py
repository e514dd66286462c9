"""A tiny hand-made tracker recording for the replay benches' tests."""

import numpy as np

from bench.tracker_replay import Recording
from evaluation import EvalBox, Sequence
from perception.types import Detection, Homography

SIZE = (360, 360)


def hover_recording(n: int = 60) -> Recording:
    """A lone drone 40 px right of the centre on a static camera whose homographies are the
    identity, detected on every frame but every third (no box is reported then: HOTA about 2/3)."""
    gt, inputs = [], []
    for f in range(n):
        box = (200.0, 170.0, 220.0, 180.0)
        gt.append(EvalBox(frame=f, track_id=1, box=box))
        dets = [] if f % 3 == 2 else [Detection(np.array(box), 0.9)]
        inputs.append((dets, None if f == 0 else Homography(np.eye(3), "imu+flow", 1.0), f / 10, SIZE))
    seq = Sequence("S1", gt, num_frames=n, meta={"camera": "Stationary", "description": "hover"})
    return Recording("S1", inputs, gt=seq, detections=None, pred=Sequence("S1", [], num_frames=n))
