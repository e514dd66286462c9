"""A run's summary counts the targets the MAVLink output left out because their range was too wide."""

from __future__ import annotations

import json

import pytest

from app.config import load_app_config
from app.runtime.pipeline import Pipeline
from app.runtime.session import run_session
from mavlink_bridge.testing import free_udp_port
from perception.geometry import TargetGeometry
from sim_fixtures.fake_autopilot import FakeAutopilot, synthetic_telemetry
from tests.app.test_run_mavlink import OneTarget, PacedLive, Passthrough, SpyEgo


@pytest.mark.parametrize("gate", [0.6, 100.0])
def test_an_unclassified_target_is_ranged_but_not_sent_and_the_summary_counts_it(tmp_path, gate):
    port = free_udp_port()
    one = OneTarget()  # a confirmed track the classifier never names: its range spans every class
    pipeline = Pipeline(SpyEgo(), one, one, Passthrough(), TargetGeometry())
    cfg = load_app_config(
        overrides={
            "mavlink": {
                "url": f"udpin:127.0.0.1:{port}",
                "system_id": 1,
                "send_adsb": True,
                "send_obstacle_distance_3d": True,
                "max_range_sigma_rel": gate,
                "adsb_max_range_sigma_rel": gate,
            },
            "runtime": {"progress": False},
            "outputs": {"video": False},
        }
    )
    with FakeAutopilot(f"udpout:127.0.0.1:{port}", synthetic_telemetry(30.0)) as ap:
        summary = run_session(cfg, tmp_path / "run", pipeline=pipeline, source=PacedLive(20))
        kinds = {k[0] for k in ap.received}
        # The bridge's keep-alive OBSTACLE_DISTANCE_3D ("nothing near", an all-zero vector) is not a target.
        obstacles = [
            m
            for _, m in ap.received_log
            if m.get_type() == "OBSTACLE_DISTANCE_3D" and (m.x, m.y, m.z) != (0.0, 0.0, 0.0)
        ]
    assert summary["frames"] == 20
    if gate < 1:
        assert summary["mavlink_range_too_uncertain"] > 0
        assert "ADSB_VEHICLE" not in kinds and not obstacles
    else:  # the same target with the gate wide open goes out: the gate is what held it back
        assert summary["mavlink_range_too_uncertain"] == 0 and obstacles
    lines = (tmp_path / "run" / "tracks.jsonl").read_text().splitlines()
    ranged = [t["range"] for line in lines for t in json.loads(line)["tracks"] if t.get("range")]
    assert ranged and all(r["sigma_m"] > r["range_m"] for r in ranged)  # still written, with its spread
