"""Fixtures for the MAVLink bridge tests (everything on 127.0.0.1)."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
# Real ArduPilot SITL tlogs (see their README), copied from ../shared/fixtures/sitl so a bare clone has them.
SITL = REPO / "sim_fixtures" / "sitl_logs"


@pytest.fixture(scope="session")
def sitl_dir() -> Path:
    assert SITL.is_dir(), f"SITL fixtures not found at {SITL}"
    return SITL


@pytest.fixture(scope="session")
def sitl_samples(sitl_dir):
    from sim_fixtures.fake_autopilot import telemetry_from_tlog

    return telemetry_from_tlog(sitl_dir / "b_yaw_sweep.tlog")
