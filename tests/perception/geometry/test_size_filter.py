"""The per-track angular-size filter: steady ranges from jittering boxes, no lag, no blending of targets."""

import math

import numpy as np
import pytest

from app.config_loading import validate
from app.errors import ConfigError
from mavlink_bridge.config import MavlinkConfig
from perception.geometry import GeometryConfig, TargetGeometry
from perception.geometry.range_mixture import range_too_uncertain
from perception.types import CameraIntrinsics, Frame, Track, TrackState

W = H = 360
INTR = CameraIntrinsics.from_hfov(W, H, 0.6)
DRONE_M = 0.6  # the default drone prior
FPS = 10.0


def _geo(enabled: bool = True, **kw) -> TargetGeometry:
    return TargetGeometry(GeometryConfig(size_filter={"enabled": enabled, **kw}))


def _frame(i: int) -> Frame:
    return Frame(np.zeros((H, W, 3), np.uint8), i / FPS, i, "rgb", INTR)


def _track(tid: int, size_px: float, label="drone", locked=True, measured=True, scores=None) -> Track:
    c = W / 2
    box = np.array([c - size_px / 2, c - size_px / 4, c + size_px / 2, c + size_px / 4])
    t = Track(tid, box, 0.9, TrackState.CONFIRMED, label, 0.9, dict(scores or {}), locked)
    t.time_since_update = 0 if measured else 1
    return t


def _px(range_m: float, size_m: float = DRONE_M) -> float:
    """Box width (px) of a target of ``size_m`` at ``range_m`` on the test camera."""
    return 2.0 * INTR.fx * math.tan(math.atan(size_m / (2.0 * range_m)))


def _ranges(geo: TargetGeometry, sizes_px, tid: int = 1, **kw) -> list[float]:
    out = []
    for i, s in enumerate(sizes_px):
        out.append(geo.annotate(_track(tid, s, **kw), _frame(i), None, None).range.range_m)
    return out


def test_off_by_default_and_then_every_frame_ranges_from_its_own_box():
    geo = TargetGeometry()
    assert geo.size_filter is None
    r = _ranges(geo, [16.0, 17.0, 16.0])
    assert r[1] == pytest.approx(r[0] * 16.0 / 17.0, rel=1e-3)


def test_a_box_jittering_by_one_pixel_gets_a_steady_range():
    rng = np.random.default_rng(3)
    true_px = 16.0
    sizes = true_px + rng.choice([-1.0, 1.0], size=60)  # +-1 px every frame, the target holding still
    raw, smooth = _ranges(_geo(False), sizes), _ranges(_geo(True), sizes)
    truth = DRONE_M / (2.0 * math.tan(math.atan(true_px / (2.0 * INTR.fx))))
    jump_raw = np.mean(np.abs(np.diff(np.log(raw[10:]))))
    jump_smooth = np.mean(np.abs(np.diff(np.log(smooth[10:]))))
    assert jump_raw > 0.05  # half the frames switch between 15 and 17 px, a 12 % range jump
    assert jump_smooth < jump_raw / 2

    def rms(r):
        return float(np.sqrt(np.mean(np.log(np.array(r[20:]) / truth) ** 2)))

    assert rms(smooth) < rms(raw) / 2  # and closer to the truth, not only steadier


def test_an_approaching_target_is_followed_without_lag():
    # A drone closing from 120 m to 40 m in 6 s (a log-size rate that grows as it nears).
    rng_m = np.linspace(120.0, 40.0, 61)
    rng_px = [_px(r) for r in rng_m]
    noisy = np.array(rng_px) * np.exp(np.random.default_rng(5).normal(0.0, 0.05, len(rng_px)))
    est = np.array(_ranges(_geo(True), noisy))
    rel = np.abs(est / rng_m - 1.0)
    raw_rel = np.abs(np.array(_ranges(_geo(False), noisy)) / rng_m - 1.0)
    assert np.median(rel[15:]) < np.median(raw_rel[15:])
    assert np.max(rel[-10:]) < 0.05  # still on the truth at the end, where the rate is fastest


def test_the_id_handed_to_another_target_restarts_the_filter():
    sizes = [20.0] * 30 + [60.0] * 5  # a target three times larger takes over the ID
    est = _ranges(_geo(True), sizes)
    assert est[30] == pytest.approx(est[0] / 3.0, rel=1e-6)  # this frame's box alone, not a blend


def test_a_coasting_track_reports_the_prediction_and_keeps_the_filter():
    geo = _geo(True)
    for i in range(20):
        geo.annotate(_track(1, 20.0), _frame(i), None, None)
    coast = geo.annotate(_track(1, 80.0, measured=False), _frame(20), None, None)
    back = geo.annotate(_track(1, 20.0), _frame(21), None, None)
    ref = geo.annotate(_track(2, 20.0), _frame(21), None, None)  # a fresh track with the same box
    assert coast.range.range_m == pytest.approx(ref.range.range_m, rel=0.01)  # the 80-px box ignored
    assert back.range.range_m == pytest.approx(ref.range.range_m, rel=0.01)
    assert back.range.sigma_m < ref.range.sigma_m  # twenty frames of evidence, not one


def test_sigma_shrinks_with_evidence_but_never_below_the_class_size_spread():
    cfg = GeometryConfig(size_filter={"enabled": True})
    geo = TargetGeometry(cfg)
    est = [geo.annotate(_track(1, 12.0), _frame(i), None, None).range for i in range(40)]
    rel = [e.sigma_m / e.range_m for e in est]
    prior = cfg.size_priors["drone"].sigma_rel
    per_frame = math.hypot(prior, math.hypot(1.0 / 12.0, cfg.size_filter.box_sigma_rel))
    assert rel[0] == pytest.approx(per_frame, rel=1e-6)
    assert rel[-1] < rel[0]
    assert prior < rel[-1] < prior * 1.02


def test_an_uncertain_class_still_gets_a_wide_sigma_and_no_traffic_report():
    geo = _geo(True)
    scores = {"drone": 0.5, "bird": 0.1, "airplane": 0.3, "helicopter": 0.1}
    for i in range(30):
        t = geo.annotate(_track(1, 30.0, label="drone", locked=False, scores=scores), _frame(i), None, None)
    gate = MavlinkConfig().adsb_max_range_sigma_rel
    assert t.range.sigma_m / t.range.range_m > 1.0
    assert range_too_uncertain(t.range.range_m, t.range.sigma_m, gate)


def test_tracks_unseen_for_the_gap_are_forgotten():
    geo = _geo(True, max_gap_s=1.0)
    for tid in range(1, 6):
        geo.annotate(_track(tid, 20.0), _frame(0), None, None)
    assert len(geo.size_filter) == 5
    for i in range(1, 40):
        geo.annotate(_track(9, 20.0), _frame(i), None, None)
    assert len(geo.size_filter) == 1


@pytest.mark.parametrize(("key", "value"), [("box_sigma_rel", -0.1), ("rate_noise", 0.0), ("max_gap_s", 0)])
def test_a_bad_filter_setting_names_its_key(key, value):
    with pytest.raises(ConfigError, match=f"size_filter.{key}"):
        validate({"size_filter": {key: value}}, GeometryConfig, "geometry")


@pytest.mark.parametrize("spec", ["sim:M2", "flight.mp4"])
def test_both_profiles_range_from_the_filtered_size(spec):
    from app.config import load_app_config

    cfg = load_app_config(None, {"source": {"spec": spec}})
    assert cfg.geometry.size_filter.enabled
    assert TargetGeometry(cfg.geometry).size_filter is not None
