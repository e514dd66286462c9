"""The output box alone: a matched track reports its detection's box, or its Kalman box (``output.box``)."""

import numpy as np
import pytest

from common.config_loading import validate
from common.errors import ConfigError
from evaluation.matching import iou_matrix
from perception.tracking import ByteTracker, TrackerConfig
from perception.types import Detection

FPS = 30.0
TRUTH = np.array([300.0, 200.0, 340.0, 230.0])  # a 40 x 30 px target crossing the image at 60 px/s
SPEED = np.array([60.0, 0.0, 60.0, 0.0])


def _jittered(seed: int, frames: int = 90) -> list[tuple[np.ndarray, Detection]]:
    """(truth box, its detection) per frame: every edge of the detection off by ~3 px, as a real
    detector's boxes wobble around a steady target."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(frames):
        truth = TRUTH + SPEED * k / FPS
        out.append((truth, Detection(truth + rng.normal(0.0, 3.0, 4), 0.8)))
    return out


def _run(
    box: str, seed: int, velocity_noise: float | None = None
) -> tuple[list[float], list[float], list[bool], list[float]]:
    """IoU with the truth of each reported box and of its detection, whether they are equal, and the
    reported box's centre ahead (+) or behind (-) the truth along the motion, px."""
    settings: dict = {"output": {"box": box}}
    if velocity_noise is not None:
        settings["kalman"] = {"std_weight_velocity": velocity_noise}
    tracker = ByteTracker(validate(settings, TrackerConfig, "tracker"))
    reported, detected, same, ahead = [], [], [], []
    for k, (truth, det) in enumerate(_jittered(seed)):
        tracks = tracker.update([det], None, k / FPS, (640, 480))
        for t in tracks:
            assert t.track_id == 1
            reported.append(float(iou_matrix(np.array([t.box]), truth[None])[0, 0]))
            detected.append(float(iou_matrix(det.box[None], truth[None])[0, 0]))
            same.append(bool(np.array_equal(t.box, det.box)))
            ahead.append(float((t.box[0] + t.box[2] - truth[0] - truth[2]) / 2))
    return reported, detected, same, ahead


def test_the_default_reports_the_matched_detections_own_box():
    reported, detected, same, _ = _run("detection", seed=1)
    assert len(reported) >= 88 and all(same)
    assert reported == detected


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_filtered_box_is_nearer_the_truth_than_the_jittering_detections(seed):
    reported, detected, same, ahead = _run("filtered", seed)
    assert len(reported) >= 88 and not any(same)
    settled = slice(15, None)  # once the filter has its velocity
    assert np.mean(reported[settled]) > np.mean(detected[settled]) + 0.02
    # It follows the moving target rather than lagging behind it (2 px/frame).
    assert abs(np.mean(ahead[settled])) < 1.0


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_lower_velocity_noise_lets_the_filtered_box_average_more_of_the_jitter(seed):
    # The real camera's setting (ByteTrack's velocity noise) against the stage's, same detections.
    stage, *_ = _run("filtered", seed)
    real, _, _, ahead = _run("filtered", seed, velocity_noise=0.00625)
    assert np.mean(real[15:]) > np.mean(stage[15:]) + 0.01
    assert abs(np.mean(ahead[15:])) < 1.0


def test_an_unknown_box_choice_is_one_error_naming_the_key():
    with pytest.raises(ConfigError, match="output.box"):
        validate({"output": {"box": "smoothed"}}, TrackerConfig, "tracker")
