"""SITL in the loop: ``--source sim:S4 --mavlink URL`` renders its camera from the link's attitude and
position (defect 3: simulated sources ignored the autopilot, their geolocations sat ~15,700 km away
from SITL's home).

The fake autopilot flies a real SITL log (hover, no gimbal, like SITL without a mount) with a yaw
step added; the run uses the real pipeline (detector, tracker, geometry).
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from app.config import load_app_config
from app.runtime.session import run_session
from app.sources.sim_source import SimSource
from mavlink_bridge.targets import box_iou
from mavlink_bridge.testing import free_udp_port
from sim_fixtures.autopilot import FakeAutopilot, telemetry_from_tlog
from sim_fixtures.replay import SITL_LOG_DIR

STEP_AT_S, STEP = 3.5, math.radians(8.0)
DRONE = {"size_m": 0.35, "sigma_rel": 0.35}


def _hover_with_a_yaw_step():
    out = []
    for a, p in telemetry_from_tlog(SITL_LOG_DIR / "a_hover.tlog"):
        yaw = a.yaw + (STEP if a.timestamp >= STEP_AT_S else 0.0)
        out.append((dataclasses.replace(a, yaw=_wrap(yaw), gimbal_q=None), p))
    return out


class _Spy:
    """The source as the session sees it, keeping each item's ground truth."""

    def __init__(self, src: SimSource):
        self.src, self.gt = src, {}

    info = property(lambda self: self.src.info)
    warnings = property(lambda self: self.src.warnings)

    def fly_from(self, *args):
        self.src.fly_from(*args)

    def __iter__(self):
        for item in self.src:
            self.gt[item.frame.seq] = item.gt
            yield item

    def close(self):
        self.src.close()


class _Keep:
    name = "keep"

    def __init__(self):
        self.results = []

    def open(self, ctx):
        pass

    def write(self, result):
        self.results.append(result)

    def close(self):
        pass


def _metres(lat1, lon1, lat2, lon2) -> float:
    dn = math.radians(lat2 - lat1) * 6371000.0
    de = math.radians(lon2 - lon1) * 6371000.0 * math.cos(math.radians(lat1))
    return math.hypot(dn, de)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


@pytest.mark.parametrize("scenario", ["M2", "S4"])
def test_a_sim_source_is_flown_by_the_link_and_geolocates_around_the_links_home(tmp_path, scenario):
    samples = _hover_with_a_yaw_step()
    port = free_udp_port()
    cfg = load_app_config(
        overrides={
            "source": {"spec": f"sim:{scenario}", "sim_duration_s": 5.5, "sim_link_loop": False},
            "mavlink": {"url": f"udpin:127.0.0.1:{port}"},
            "runtime": {"progress": False},
            "outputs": {"video": False},
            # The scenes hold drones only: every label ranges with the drone's size prior, so the
            # geolocation error measures the link's pose and anchoring, not the classifier.
            "geometry": {"size_priors": {k: DRONE for k in ("drone", "bird", "helicopter", "airplane")}},
        }
    )
    src = _Spy(SimSource(scenario, duration_s=5.5))
    keep = _Keep()
    with FakeAutopilot(f"udpout:127.0.0.1:{port}", samples, loop=False) as ap:
        summary = run_session(cfg, tmp_path / "run", source=src, extra_sinks=[keep])
        t_step = ap.host_time_of_boot_ms(int(STEP_AT_S * 1000))
    frames = src.src.flown
    assert frames is not None and summary["frames"] >= 8 and summary["source"]["live"]
    flown = frames.flown
    fps = flown.scenario.fps

    # The camera is the link's vehicle on the scenario's mount (no gimbal on this link): its heading
    # is the link's yaw plus the mount's pan, turned into the scenario's world at the anchor.
    rendered = frames.rendered  # (seq, scene index, host time, camera yaw, link yaw)
    for _, index, _, cam_yaw, link_yaw in rendered:
        assert abs(_wrap(cam_yaw - link_yaw - flown.mount_pan(index / fps))) < math.radians(0.5)
    # ... and follows the link's 8 deg yaw step within 2 frames.
    k = next(i for i, r in enumerate(rendered) if r[2] >= t_step)
    before = [r for r in rendered if r[2] < t_step - 0.05]
    assert before and k + 1 < len(rendered)
    turned = math.degrees(_wrap(rendered[k + 1][4] - before[-1][4]))
    assert abs(turned - 8.0) < 1.5, f"camera turned {turned:.1f} deg two frames after the link's 8 deg step"
    if scenario == "S4":  # a still camera: the picture shifts left by about fx * tan(8 deg)
        fx = src.info.intrinsics.fx

        def centre_x(seq, tid):
            return next(((g.box[0] + g.box[2]) / 2 for g in src.gt.get(seq, []) if g.track_id == tid), None)

        s_before, s_after = rendered[k - 1][0], rendered[k + 1][0]
        shifts = [
            centre_x(s_before, g.track_id) - centre_x(s_after, g.track_id)
            for g in src.gt.get(s_before, [])
            if centre_x(s_after, g.track_id) is not None
        ]
        assert shifts and all(0.6 * fx * math.tan(STEP) < x < 1.6 * fx * math.tan(STEP) for x in shifts), (
            shifts
        )

    # The world is anchored at the link's first fix (SITL's home), and geolocations land there.
    home = next(p for _, p in samples if p is not None)
    assert _metres(flown.anchor.lat_deg, flown.anchor.lon_deg, home.lat_deg, home.lon_deg) < 5.0
    index_of = {r[0]: r[1] for r in rendered}
    errors = []
    for res in keep.results:
        for tr in res.tracks:
            if tr.geo is None or tr.state.name != "CONFIRMED":
                continue
            hits = [(g, box_iou(tr.box, g.box)) for g in src.gt.get(res.frame.seq, [])]
            g, iou = max(hits, key=lambda h: h[1], default=(None, 0.0))
            if g is None or iou < 0.3:
                continue
            lat, lon, _ = flown.truth_geodetic(g.track_id, index_of[res.frame.seq] / fps)
            assert _metres(lat, lon, home.lat_deg, home.lon_deg) < 500.0  # the targets are around home
            errors.append(_metres(tr.geo.lat_deg, tr.geo.lon_deg, lat, lon))
    assert len(errors) >= 3, "confirmed, geolocated tracks on the flown camera"
    assert max(errors) < 50.0, f"geolocation errors {sorted(round(e, 1) for e in errors)} m"
