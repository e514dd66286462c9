"""The simulated camera's shipped encoder and prototypes know the simulator's targets.

Crops are rendered with suite seed 0, which calibrated the files but gave them no training crop
(training/sim_encoder_train.py renders seeds 1-4 and random samples). The real camera's files stay
what the real profile loads.
"""

from __future__ import annotations

from collections import Counter
from functools import cache

import numpy as np
import pytest

from app.config import load_app_config
from perception.classification.crops import square_crop
from perception.classification.voting import build_track_classifier, classify_crops
from sim_fixtures.scenario import get_scenario


@cache
def _classifier(modality: str):
    cfg = load_app_config(None, {"source": {"spec": "sim:M2"}})
    assert cfg.profile.name == "sim"
    return build_track_classifier(cfg.classifier, modality)


def _crops(scenario: str, cls: str, modality: str, n_frames: int = 24) -> list[np.ndarray]:
    sc = get_scenario(scenario, seed=0, width=360, height=360, hfov=0.6)
    key = "rgb" if modality == "rgb" else "thermal"
    out = []
    for i in range(0, sc.num_frames, max(1, sc.num_frames // n_frames)):
        f = sc.render_frame(i, (key,))
        img = f.images[key] if f.images[key].ndim == 3 else np.repeat(f.images[key][..., None], 3, axis=2)
        for g in f.gt:
            x1, y1, x2, y2 = g.box
            if g.class_name == cls and max(x2 - x1, y2 - y1) >= 3:
                out.append(square_crop(img, g.box, 96, 1.5, 32.0))
    return out


@pytest.mark.parametrize("modality", ["rgb", "ir"])
@pytest.mark.parametrize(
    ("scenario", "cls"), [("X3", "helicopter"), ("X2", "airplane"), ("M2", "drone"), ("X1", "bird")]
)
def test_rendered_targets_read_as_their_class_in_both_cameras(modality, scenario, cls):
    tc = _classifier(modality)
    crops = _crops(scenario, cls, modality)
    assert len(crops) >= 5
    labels = Counter(r.label for r in classify_crops(tc.encoder, tc.classifier, crops))
    # Per crop over the whole scenario, not per track: a track's vote needs its class to lead, not
    # every crop right (the thermal helicopter, a warm blob of ~20 x 8 px, is the weakest case).
    assert labels.most_common(1)[0][0] == cls, labels
    assert labels[cls] / len(crops) >= (0.6 if modality == "ir" else 0.7), labels


def test_the_real_camera_keeps_the_real_encoders_and_prototypes():
    real = load_app_config(None, {"source": {"spec": "flight.mp4"}}).classifier
    sim = load_app_config(None, {"source": {"spec": "sim:M2"}}).classifier
    assert (real.rgb_encoder, real.ir_encoder) == (
        "models/classifier/rgb_encoder.onnx",
        "models/classifier/ir_encoder.onnx",
    )
    assert (real.rgb_prototypes, real.ir_prototypes) == (
        "models/classifier/prototypes_rgb.npz",
        "models/classifier/prototypes_ir.npz",
    )
    assert sim.rgb_encoder == sim.ir_encoder == "models/classifier/sim_encoder.onnx"
