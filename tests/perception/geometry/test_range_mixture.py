"""Range from the class probabilities: a mixture over the class size priors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mavlink_bridge.config import MavlinkConfig
from perception.geometry import TargetGeometry
from perception.geometry.config import GeometryConfig
from perception.geometry.range_mixture import class_weights, range_too_uncertain
from perception.types import CameraIntrinsics, Frame, Track, TrackState

W = H = 360
INTR = CameraIntrinsics.from_hfov(W, H, 0.6)
FRAME = Frame(np.zeros((H, W, 3), np.uint8), 0.0, 0, "rgb", INTR)
GATE = MavlinkConfig().max_range_sigma_rel  # obstacles (OBSTACLE_DISTANCE_3D)
ADSB_GATE = MavlinkConfig().adsb_max_range_sigma_rel  # traffic (ADSB_VEHICLE)
DRONE = GeometryConfig().size_priors["drone"]


def _ranged(label, scores, locked, true_range=60.0, size_m=DRONE.size_m):
    w_px = INTR.fx * size_m / true_range
    c = W / 2
    t = Track(
        1,
        np.array([c - w_px / 2, c - w_px / 2, c + w_px / 2, c + w_px / 2]),
        0.9,
        TrackState.CONFIRMED,
        label=label,
        class_scores=scores,
        class_locked=locked,
    )
    return TargetGeometry().annotate(t, FRAME, None, None).range


def _inside_2_sigma(est, true_range):
    s = est.sigma_m / est.range_m
    return abs(math.log(true_range / est.range_m)) <= 2 * s


def test_a_locked_class_gets_its_own_prior_and_a_range_narrow_enough_to_send():
    est = _ranged("drone", {"drone": 0.7, "bird": 0.2, "airplane": 0.05, "helicopter": 0.05}, True)
    assert est.prior_class == "drone" and est.range_m == pytest.approx(60.0, rel=1e-6)
    w_px = INTR.fx * DRONE.size_m / 60.0  # the prior's spread and one pixel of box error, nothing else
    assert est.sigma_m / est.range_m == pytest.approx(math.hypot(DRONE.sigma_rel, 1.0 / w_px), rel=0.01)
    assert not range_too_uncertain(est.range_m, est.sigma_m, GATE)


def test_an_uncertain_class_gets_a_wide_range_that_still_holds_the_truth():
    # Drone or airplane? The range is the likelier class's, its spread reaches the other's.
    scores = {"drone": 0.55, "bird": 0.0, "airplane": 0.45, "helicopter": 0.0}
    est = _ranged("drone", scores, False)
    assert est.prior_class == "drone" and est.range_m == pytest.approx(60.0, rel=1e-6)
    assert est.sigma_m / est.range_m > 2.0
    assert range_too_uncertain(est.range_m, est.sigma_m, GATE)
    # Were it the airplane (35 m at 100x the range), the truth is still inside +-2 sigma.
    plane = _ranged("drone", scores, False, true_range=6000.0, size_m=35.0)
    assert _inside_2_sigma(plane, 6000.0)


def test_a_confident_but_unlocked_class_is_wider_than_the_same_class_locked():
    scores = {"drone": 0.97, "bird": 0.01, "airplane": 0.01, "helicopter": 0.01}
    unlocked, locked = _ranged("drone", scores, False), _ranged("drone", scores, True)
    assert unlocked.range_m == pytest.approx(locked.range_m)
    assert unlocked.sigma_m > 1.5 * locked.sigma_m
    # Still unsettled, it is held back from the MAVLink output, traffic reports included; once
    # locked it goes out.
    assert range_too_uncertain(unlocked.range_m, unlocked.sigma_m, ADSB_GATE)
    assert not range_too_uncertain(locked.range_m, locked.sigma_m, GATE)


def test_no_class_at_all_spreads_over_every_prior():
    cfg = GeometryConfig()
    w = class_weights("unknown", {}, False, cfg)
    assert w == pytest.approx({c: 0.25 for c in cfg.size_priors})
    est = _ranged("unknown", {}, False)
    assert est.prior_class == "unknown" and range_too_uncertain(est.range_m, est.sigma_m, GATE)


def test_top_label_model_keeps_the_label_prior_alone():
    cfg = GeometryConfig(range_model="top_label")
    t = Track(1, np.array([170.0, 170, 174, 174]), 0.9, TrackState.CONFIRMED, label="drone")
    t.class_scores = {"drone": 0.5, "airplane": 0.5}
    est = TargetGeometry(cfg).annotate(t, FRAME, None, None).range
    assert est.sigma_m / est.range_m == pytest.approx(math.hypot(DRONE.sigma_rel, 1.0 / 4.0), rel=0.01)
    mixed = TargetGeometry().annotate(t, FRAME, None, None).range
    assert mixed.sigma_m / mixed.range_m > 2.0
