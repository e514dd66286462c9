"""The sim profile's size priors are the simulator's own, and they range its targets within their sigma."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from app.config import load_app_config
from perception.geometry import TargetGeometry
from perception.geometry.config import GeometryConfig
from perception.geometry.target import size_extent
from perception.types import CameraIntrinsics
from sim_fixtures.size_priors import DERIVATION_SEEDS, derive, extent_samples, silhouette_extent

INTR = CameraIntrinsics.from_hfov(360, 360, 0.6)


def _prim(kind: str, half: tuple[float, float, float]):
    return SimpleNamespace(kind=kind, center=np.zeros(3), axes=np.diag(half))


def test_silhouette_of_a_box_and_an_ellipsoid_seen_from_the_side():
    # Seen along north with up = -down (NED): width runs east-west, height up-down.
    for kind in ("box", "ell"):
        w, h = silhouette_extent(
            [_prim(kind, (1.0, 0.5, 0.1))], np.array([1.0, 0, 0]), np.array([0, 0, -1.0])
        )
        assert (w, h) == pytest.approx((1.0, 0.2))
    # A box seen along its diagonal shows more than either side; an ellipsoid does not.
    d = np.array([1.0, 1.0, 0.0])
    w_box, _ = silhouette_extent([_prim("box", (1.0, 1.0, 0.1))], d, np.array([0, 0, -1.0]))
    w_ell, _ = silhouette_extent([_prim("ell", (1.0, 1.0, 0.1))], d, np.array([0, 0, -1.0]))
    assert w_box == pytest.approx(2 * math.sqrt(2)) and w_ell == pytest.approx(2.0)


def _sim_geometry() -> GeometryConfig:
    return load_app_config(None, profile="sim").geometry


def test_the_sim_profile_holds_the_derived_drone_prior():
    geo = _sim_geometry()
    quick = derive(DERIVATION_SEEDS[:2], every_s=1.0, size_measure=geo.size_measure)["drone"]
    prior = geo.size_priors["drone"]
    assert abs(math.log(prior.size_m / quick.size_m)) < 0.05
    assert abs(prior.sigma_rel - quick.sigma_rel) < 0.04


@pytest.mark.slow
def test_the_sim_profile_holds_every_derived_prior():
    geo = _sim_geometry()
    for cls, fit in derive(size_measure=geo.size_measure).items():
        assert geo.size_priors[cls].size_m == pytest.approx(fit.size_m, abs=0.006), cls
        assert geo.size_priors[cls].sigma_rel == pytest.approx(fit.sigma_rel, abs=0.006), cls


def _ranged(geo: GeometryConfig, w_m: float, h_m: float, true_range: float):
    ang_w, ang_h = 2 * math.atan(w_m / (2 * true_range)), 2 * math.atan(h_m / (2 * true_range))
    return TargetGeometry(geo).estimate_range("drone", ang_w, ang_h, INTR, {"drone": 1.0}, True)


def test_a_simulator_sized_drone_gets_a_range_within_its_sigma():
    # The simulator's drones as it flies them (seeds the profile was not derived from), each seen at a
    # range where its box is 4-60 px, ranged as a locked drone.
    rng = np.random.default_rng(3)
    wh = extent_samples((900,), every_s=1.0)["drone"]
    geo, real = _sim_geometry(), GeometryConfig()
    err, inside, err_real = [], [], []
    for w, h in wh:
        px = rng.uniform(4, 60)
        r = size_extent(w, h, geo.size_measure) * INTR.fx / px
        est = _ranged(geo, w, h, r)
        err.append(abs(est.range_m - r) / r)
        inside.append(abs(math.log(r / est.range_m)) <= 2 * est.sigma_m / est.range_m)
        other = _ranged(real, w, h, r)
        err_real.append(abs(other.range_m - r) / r)
    assert len(wh) > 100
    assert np.mean(inside) >= 0.9
    assert np.median(err) <= 0.25
    # The real-world drone prior (smaller than the simulator's drones) ranges them short.
    assert np.median(err_real) > np.median(err) + 0.05


def test_the_diagonal_measure_matches_the_box_diagonal():
    geo = GeometryConfig(size_measure="diagonal")
    est = _ranged(geo, 0.6, 0.8, 50.0)  # a 0.6 x 0.8 m box: diagonal 1.0 m
    prior = geo.size_priors["drone"].size_m
    assert est.range_m == pytest.approx(50.0 * prior / 1.0, rel=1e-3)
