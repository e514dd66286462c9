"""Range sigma that holds: the truth falls within +-2 sigma as often as it says, for the sizes a class has."""

from __future__ import annotations

import math

import numpy as np

from mavlink_bridge.config import MavlinkConfig
from perception.geometry import TargetGeometry
from perception.geometry.config import GeometryConfig, SizePrior
from perception.geometry.range_mixture import range_too_uncertain
from perception.types import CameraIntrinsics, Frame, Track, TrackState

W = H = 640
INTR = CameraIntrinsics.from_hfov(W, H, 0.6)
FRAME = Frame(np.zeros((H, W, 3), np.uint8), 0.0, 0, "rgb", INTR)
GATE = MavlinkConfig().max_range_sigma_rel  # obstacles (OBSTACLE_DISTANCE_3D)
ADSB_GATE = MavlinkConfig().adsb_max_range_sigma_rel  # traffic (ADSB_VEHICLE)


def _locked_range(label: str, size_m: float, true_range: float, cfg: GeometryConfig | None = None):
    """Range of a locked ``label`` track whose box is exactly the target's angular extent."""
    w_px = 2.0 * INTR.fx * math.tan(math.atan(size_m / (2.0 * true_range)))
    c = W / 2
    t = Track(
        1,
        np.array([c - w_px / 2, c - w_px / 4, c + w_px / 2, c + w_px / 4]),
        0.9,
        TrackState.CONFIRMED,
        label=label,
        class_scores={label: 1.0},
        class_locked=True,
    )
    return TargetGeometry(cfg or GeometryConfig()).annotate(t, FRAME, None, None).range


def _coverage(label: str, sizes, ranges, cfg: GeometryConfig | None = None) -> float:
    inside = []
    for size_m, true_range in zip(sizes, ranges, strict=True):
        est = _locked_range(label, size_m, true_range, cfg)
        inside.append(abs(math.log(true_range / est.range_m)) <= 2.0 * est.sigma_m / est.range_m)
    return float(np.mean(inside))


def test_a_small_box_gets_a_wider_relative_sigma_than_a_large_one():
    small = _locked_range("drone", 0.6, 200.0)  # ~3 px
    large = _locked_range("drone", 0.6, 10.0)  # ~60 px
    assert small.sigma_m / small.range_m > large.sigma_m / large.range_m
    # The box's pixel error shrinks with its size; what is left is the class's own size spread.
    prior = GeometryConfig().size_priors["drone"].sigma_rel
    assert large.sigma_m / large.range_m < prior * 1.01


def test_airplanes_of_both_kinds_fall_inside_two_sigma_and_are_too_loose_to_send():
    # Light aircraft (9-15 m span) and airliners (28-65 m), log-uniform within each, at ranges
    # where their boxes are 6-60 px: both kinds belong to the class, so both must be covered.
    rng = np.random.default_rng(0)
    light = np.exp(rng.uniform(np.log(9), np.log(15), 100))
    liners = np.exp(rng.uniform(np.log(28), np.log(65), 100))
    sizes = np.concatenate([light, liners])
    ranges = sizes * INTR.fx / rng.uniform(6, 60, sizes.size)
    assert _coverage("airplane", sizes, ranges) >= 0.9
    # A prior at the airliners alone misses the light aircraft with a confident sigma.
    narrow = dict(GeometryConfig().size_priors)
    narrow["airplane"] = SizePrior(size_m=35.0, sigma_rel=0.5)
    assert _coverage("airplane", sizes, ranges, GeometryConfig(size_priors=narrow)) < 0.8
    # Light aircraft or airliner, the box cannot say: a locked airplane's range is too loose for an
    # obstacle message but goes out as traffic; a locked drone's goes out as both.
    est = _locked_range("airplane", 11.0, 1500.0)
    assert range_too_uncertain(est.range_m, est.sigma_m, GATE)
    assert not range_too_uncertain(est.range_m, est.sigma_m, ADSB_GATE)
    drone = _locked_range("drone", 0.6, 60.0)
    assert not range_too_uncertain(drone.range_m, drone.sigma_m, GATE)


def test_drones_from_palm_sized_to_a_metre_and_a_half_fall_inside_two_sigma():
    rng = np.random.default_rng(1)
    sizes = np.exp(rng.uniform(np.log(0.3), np.log(1.5), 200))  # visible extent, rotors included
    ranges = sizes * INTR.fx / rng.uniform(4, 60, sizes.size)
    assert _coverage("drone", sizes, ranges) >= 0.9
