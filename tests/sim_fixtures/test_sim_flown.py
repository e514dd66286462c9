"""A scenario flown by a link: the anchor on the link's map, the camera from the link's attitude."""

from __future__ import annotations

import math

import numpy as np
import pytest

from perception.geometry.rotations import (
    R_GIMBAL_FROM_CAM,
    camera_rotation,
    gimbal_euler_to_quat,
    matrix_to_euler,
)
from perception.types import Attitude, VehiclePosition
from sim_fixtures.flown import FlownScenario
from sim_fixtures.scenario import get_scenario

HOME = VehiclePosition(0.0, -35.363261, 149.165230, 584.0, 0.0, 0.0, 0.0, 0.0)  # SITL's default home


def _gimbal_euler(att: Attitude) -> tuple[float, float, float]:
    return matrix_to_euler(camera_rotation(att) @ R_GIMBAL_FROM_CAM.T)


def test_the_links_first_fix_is_the_scenario_cameras_start_and_maps_round_trip():
    fl = FlownScenario(get_scenario("S1", duration_s=2.0))
    att = Attitude(0.0, 0.02, -0.01, 1.2, 0, 0, 0)
    f = fl.render(0, fl.camera_attitude(att, 0.0), HOME)
    a = fl.anchor
    assert np.allclose(a.to_scene(HOME.lat_deg, HOME.lon_deg, HOME.alt_m), a.p0)
    p = a.p0 + np.array([120.0, -40.0, -15.0])
    assert np.allclose(a.to_scene(*a.to_geodetic(p)), p, atol=1e-6)
    # The first frame looks where the scenario's own first frame looks: same targets, same boxes.
    own = get_scenario("S1", duration_s=2.0).render_frame(0)
    assert [g.track_id for g in f.gt] == [g.track_id for g in own.gt] and f.gt
    for g, o in zip(f.gt, own.gt, strict=True):
        assert np.allclose(g.box, o.box, atol=1.5)


def test_the_scenario_mount_rides_the_vehicle_unless_the_links_gimbal_is_asked_for():
    sc = get_scenario("M2", duration_s=4.0)
    with_gimbal = Attitude(0.0, 0.0, 0.5, 0.0, 0, 0, 0, gimbal_q=gimbal_euler_to_quat(0.0, -0.6, 0.0))
    for mode in ("auto", "link"):
        assert FlownScenario(sc, mode).camera_attitude(with_gimbal, 1.0) is with_gimbal
    fl = FlownScenario(sc)  # default: the scenario's mount, whatever the link's gimbal says
    assert fl.camera_attitude(with_gimbal, 1.0).gimbal_q != with_gimbal.gimbal_q
    bare = Attitude(0.0, 0.05, -0.03, 0.5, 0, 0, 0)
    for t in (0.0, 1.0, 3.0):
        cam = fl.camera_attitude(bare, t)
        _, tilt, heading = _gimbal_euler(cam)
        _, own_tilt, _ = _gimbal_euler(fl.scenario.attitude_at(t))
        assert tilt == pytest.approx(own_tilt, abs=1e-6)
        assert math.remainder(heading - (0.5 + fl.mount_pan(t)), 2 * math.pi) == pytest.approx(0.0, abs=1e-6)
    assert abs(fl.mount_pan(3.0)) > 0.05  # M2's camera turns: so does the mount


class _Fixed:
    def __init__(self, value):
        self.value = value

    def at(self, t, max_age_s=0.0):
        return self.value


@pytest.mark.parametrize("loop", [True, False])
def test_flown_frames_come_live_and_start_over_when_the_scene_ends(loop):
    import itertools
    import time

    from app.sources.flown_source import FlownFrames

    sc = get_scenario("S1", width=64, height=64, duration_s=0.2)  # 6 frames at 30 fps
    att = Attitude(0.0, 0.0, 0.0, 0.3, 0, 0, 0)
    frames = FlownFrames(
        FlownScenario(sc), _Fixed(att), _Fixed(HOME), image_key="rgb", modality="rgb", source_id="t",
        warnings=[], loop=loop,
    )  # fmt: skip
    t0 = time.monotonic()
    items = list(itertools.islice(frames, 10))
    assert [it.frame.seq for it in items] == list(range(len(items)))
    assert all(it.frame.timestamp >= t0 and it.attitude.yaw == pytest.approx(0.3) for it in items)
    if loop:
        assert len(items) == 10 and frames.loops >= 1
    else:
        assert len(items) <= 6 and frames.loops == 0
