"""ADSB_VEHICLE content: flags claim only what is known, tslc and squawk with intent, emitter type from
the class, and targets without a believable range withheld and counted by reason."""

from __future__ import annotations

import time

from app.sinks.base import RunContext
from app.sinks.mavlink_sink import build_mavlink_sink
from mavlink_bridge import skip_reasons
from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.mav import connect
from mavlink_bridge.mav import mavlink2 as M
from mavlink_bridge.targets import adsb_fields, adsb_skip_reason, snapshot_from_result
from mavlink_bridge.testing import free_udp_port, make_result, make_track
from perception.types import CameraIntrinsics, GeoPoint, RangeEstimate

W, H = 320, 240
GEO = GeoPoint(47.0, 8.0, 600.0, 12.0)
RNG = RangeEstimate(150.0, 20.0, "drone")


def _target(label="drone", tsu=0, geo=GEO, rng=RNG):
    tr = make_track(5, (10, 10, 30, 30), label=label, geo=geo, range=rng)
    tr.time_since_update = tsu
    return snapshot_from_result(make_result([tr], W, H), 0.0).targets[0]


def test_flags_claim_heading_and_velocity_only_once_a_velocity_is_known():
    t = _target()
    first = adsb_fields(t, 0xE00000, simulated=False, velocity_ned=None)
    assert first["flags"] & M.ADSB_FLAGS_VALID_COORDS and first["flags"] & M.ADSB_FLAGS_VALID_ALTITUDE
    assert first["flags"] & M.ADSB_FLAGS_VALID_CALLSIGN
    assert not first["flags"] & (M.ADSB_FLAGS_VALID_HEADING | M.ADSB_FLAGS_VALID_VELOCITY)
    later = adsb_fields(t, 0xE00000, simulated=True, velocity_ned=(3.0, 4.0, 0.0))
    assert later["flags"] & M.ADSB_FLAGS_VALID_HEADING and later["flags"] & M.ADSB_FLAGS_VALID_VELOCITY
    assert later["flags"] & M.ADSB_FLAGS_SIMULATED and later["hor_velocity"] == 500
    # No transponder, no squawk: 0, and the squawk flag stays clear.
    assert later["squawk"] == 0 and not later["flags"] & M.ADSB_FLAGS_VALID_SQUAWK


def test_tslc_counts_seconds_since_the_target_was_last_seen():
    assert adsb_fields(_target(), 0, False, None, fps=30.0)["tslc"] == 0
    assert adsb_fields(_target(tsu=45), 0, False, None, fps=30.0)["tslc"] == 1
    assert adsb_fields(_target(tsu=10_000), 0, False, None, fps=30.0)["tslc"] == 255


def test_emitter_type_comes_from_the_class_and_unknown_stays_unknown():
    e = {
        lab: adsb_fields(_target(lab), 0, False, None)["emitter_type"]
        for lab in ("drone", "helicopter", "unknown")
    }
    assert e == {
        "drone": M.ADSB_EMITTER_TYPE_UAV,
        "helicopter": M.ADSB_EMITTER_TYPE_ROTOCRAFT,
        "unknown": M.ADSB_EMITTER_TYPE_NO_INFO,
    }


def test_targets_without_a_believable_range_are_withheld_with_a_reason():
    assert adsb_skip_reason(_target(), 10_000.0) is None
    assert adsb_skip_reason(_target(rng=None), 10_000.0) == skip_reasons.RANGE_UNKNOWN
    assert (
        adsb_skip_reason(_target(rng=RangeEstimate(5e4, 1e3, "drone")), 10_000.0)
        == skip_reasons.RANGE_IMPLAUSIBLE
    )
    assert (
        adsb_skip_reason(_target(rng=RangeEstimate(-1.0, 1.0, "drone")), 10_000.0)
        == skip_reasons.RANGE_IMPLAUSIBLE
    )
    assert adsb_skip_reason(_target(geo=None), 10_000.0) == skip_reasons.NO_GEOLOCATION
    assert (
        adsb_skip_reason(_target(geo=GeoPoint(float("nan"), 8.0, 600.0)), 1e4) == skip_reasons.GEO_NOT_FINITE
    )


def test_the_bridge_sends_the_good_target_and_counts_the_others():
    port = free_udp_port()
    peer = connect(f"udpin:127.0.0.1:{port}", 255, 190)
    sink = build_mavlink_sink(MavlinkConfig(url=f"udpout:127.0.0.1:{port}", system_id=1, send_adsb=True))
    tracks = [
        make_track(1, (10, 10, 30, 30), geo=GEO, range=RNG),
        make_track(2, (40, 10, 60, 30), geo=GEO, range=None),
        make_track(3, (70, 10, 90, 30), geo=GEO, range=RangeEstimate(9e5, 1e3, "drone")),
    ]
    try:
        sink.open(RunContext(None, "rgb", CameraIntrinsics.from_hfov(W, H, 0.6), 20.0, simulated=True))
        sink.write(make_result(tracks, W, H))
        got, end = [], time.monotonic() + 1.0
        while time.monotonic() < end:
            m = peer.recv_match(type="ADSB_VEHICLE", blocking=True, timeout=0.1)
            if m is not None:
                got.append(m)
    finally:
        sink.close()
        peer.close()
    assert [m.callsign for m in got] == ["DRN0001"] and got[0].tslc == 0
    assert sink.bridge.status()["adsb_skipped"] == {"range_implausible": 1, "range_unknown": 1}
