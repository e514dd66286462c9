"""Primary-target selection and the fields of the target messages."""

from __future__ import annotations

import math

import pytest

from mavlink_bridge.mav import mavlink2 as M
from mavlink_bridge.targets import (
    PrimarySelector,
    adsb_fields,
    callsign,
    obstacle_xyz_frd,
    snapshot_from_result,
    tracking_image_status_fields,
)
from mavlink_bridge.testing import make_result, make_track
from perception.types import Bearing, GeoPoint, RangeEstimate, TrackState

W, H = 400, 200


def _snap(tracks):
    return snapshot_from_result(make_result(tracks, W, H), 0.0)


def test_snapshot_keeps_confirmed_and_lost_tracks_only():
    snap = _snap(
        [
            make_track(1, (0, 0, 10, 10)),
            make_track(2, (0, 0, 10, 10), TrackState.TENTATIVE),
            make_track(3, (0, 0, 10, 10), TrackState.LOST),
            make_track(4, (0, 0, 1, 1), TrackState.REMOVED),
        ]
    )
    assert [t.track_id for t in snap.targets] == [1, 3]
    assert snap.targets[1].coasting and not snap.targets[1].confirmed
    assert snap.n_tracks == 1 and (snap.width, snap.height) == (W, H) and snap.latency_ms == 12.5


def test_track_point_picks_nearest_track_and_stop_clears():
    sel = PrimarySelector(auto=True)
    snap = _snap(
        [make_track(1, (10, 10, 50, 50), score=0.99), make_track(2, (300, 100, 340, 140), score=0.5)]
    )
    assert sel.update(snap, 0.0).track_id == 1  # auto: best confirmed
    assert sel.track_point(0.70, 0.55, 0.1) == 2  # (280, 110) px: nearest the second box
    assert sel.update(snap, 0.2).track_id == 2
    # point inside a box wins over a closer centre elsewhere
    assert sel.track_point(12 / W, 12 / H, 0.3) == 1
    sel.stop()
    assert sel.update(snap, 0.4) is None and sel.update(snap, 5.0) is None  # no auto after STOP
    assert sel.track_rectangle(0.7, 0.45, 0.9, 0.75, 5.1) == 2  # overlaps box 2 best
    assert sel.update(snap, 5.2).track_id == 2


def test_commanded_target_that_disappears_falls_back():
    sel = PrimarySelector(auto=False)
    a = make_track(1, (10, 10, 50, 50))
    b = make_track(2, (300, 100, 340, 140))
    sel.update(_snap([a, b]), 0.0)
    assert sel.update(_snap([a, b]), 0.0) is None  # auto off, no command: nothing
    sel.track_point(0.8, 0.6, 0.0)
    assert sel.update(_snap([a]), 0.1) is None and sel.locked_id is None  # gone


def test_track_point_before_any_track_is_resolved_when_tracks_appear():
    sel = PrimarySelector(auto=False)
    assert sel.track_point(0.8, 0.6, 0.0) is None
    assert sel.update(_snap([make_track(7, (300, 100, 340, 140))]), 0.5).track_id == 7
    sel2 = PrimarySelector(auto=False)
    sel2.track_point(0.8, 0.6, 0.0)
    assert sel2.update(_snap([make_track(7, (300, 100, 340, 140))]), 3.0) is None  # request expired


def test_auto_prefers_drones_and_keeps_its_choice():
    sel = PrimarySelector()
    bird = make_track(1, (0, 0, 10, 10), label="bird", score=0.99)
    drone = make_track(2, (20, 0, 30, 10), label="drone", score=0.6)
    assert sel.update(_snap([bird, drone]), 0).track_id == 2
    better = make_track(3, (40, 0, 50, 10), label="drone", score=0.9)
    assert sel.update(_snap([bird, drone, better]), 0).track_id == 2  # no flapping


def test_tracking_status_rectangle_is_normalised_and_clamped():
    snap = _snap([make_track(1, (-20, 50, 100, 250))])
    f = tracking_image_status_fields(snap.targets[0], W, H)
    assert (f["rec_top_x"], f["rec_top_y"], f["rec_bottom_x"], f["rec_bottom_y"]) == (0.0, 0.25, 0.25, 1.0)
    assert f["tracking_status"] == M.CAMERA_TRACKING_STATUS_FLAGS_ACTIVE
    assert f["tracking_mode"] == M.CAMERA_TRACKING_MODE_RECTANGLE
    coast = _snap([make_track(1, (0, 0, 10, 10), time_since_update=2)]).targets[0]
    assert (
        tracking_image_status_fields(coast, W, H)["tracking_status"] & M.CAMERA_TRACKING_STATUS_FLAGS_COASTING
    )
    idle = tracking_image_status_fields(None, W, H)
    assert idle["tracking_status"] == M.CAMERA_TRACKING_STATUS_FLAGS_IDLE and math.isnan(idle["rec_top_x"])


def test_adsb_fields():
    t = _snap([make_track(42, (0, 0, 10, 10), geo=GeoPoint(47.5, 8.25, 612.3, 15.0))]).targets[0]
    f = adsb_fields(t, 0xE00000, simulated=True, velocity_ned=(0.0, 10.0, -1.0))
    assert f["callsign"] == b"DRN0042" and callsign(t) == "DRN0042"
    assert f["ICAO_address"] == 0xE00000 + 42 and f["emitter_type"] == M.ADSB_EMITTER_TYPE_UAV
    assert (f["lat"], f["lon"], f["altitude"]) == (475000000, 82500000, 612300)
    assert f["heading"] == 9000 and f["hor_velocity"] == 1000 and f["ver_velocity"] == 100
    need = (
        M.ADSB_FLAGS_VALID_COORDS
        | M.ADSB_FLAGS_VALID_ALTITUDE
        | M.ADSB_FLAGS_VALID_HEADING
        | M.ADSB_FLAGS_VALID_VELOCITY
        | M.ADSB_FLAGS_VALID_CALLSIGN
        | M.ADSB_FLAGS_SIMULATED
    )
    assert f["flags"] & need == need
    assert not adsb_fields(t, 0xE00000, simulated=False, velocity_ned=None)["flags"] & M.ADSB_FLAGS_SIMULATED
    msg = M.MAVLink_adsb_vehicle_message(**f)
    assert msg.pack(M.MAVLink(None, 1, 191))  # encodes


def test_obstacle_position_body_frd():
    b = Bearing(az_cam=0, el_cam=0, az_body=math.radians(90), el_body=math.radians(30))
    t = _snap([make_track(1, (0, 0, 1, 1), bearing=b, range=RangeEstimate(100.0, 10.0, "drone"))]).targets[0]
    x, y, z = obstacle_xyz_frd(t)
    assert x == pytest.approx(0.0, abs=1e-9) and y == pytest.approx(100 * math.cos(math.radians(30)))
    assert z == pytest.approx(-50.0)  # above the vehicle: negative down
    assert obstacle_xyz_frd(_snap([make_track(1, (0, 0, 1, 1), bearing=b)]).targets[0]) is None
