"""Fixtures for the MAVLink bridge tests (everything on 127.0.0.1)."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SITL = REPO.parent / "shared" / "fixtures" / "sitl"  # real ArduPilot SITL tlogs (see its README)


@pytest.fixture(scope="session")
def sitl_dir() -> Path:
    assert SITL.is_dir(), f"SITL fixtures not found at {SITL}"
    return SITL


@pytest.fixture(scope="session")
def sitl_samples(sitl_dir):
    from sim_fixtures.fake_autopilot import telemetry_from_tlog

    return telemetry_from_tlog(sitl_dir / "b_yaw_sweep.tlog")
