"""Telemetry the fake autopilot replays: a ``telemetry.csv``, a real SITL ``.tlog``, a simulator
scenario, or a built-in synthetic flight (each a list of ``(Attitude, VehiclePosition | None)``)."""

from __future__ import annotations

import math
from pathlib import Path

from mavlink_bridge.tlog import Sample, TlogError, read_tlog
from perception.types import Attitude, VehiclePosition


class TelemetryError(ValueError):
    """A telemetry source could not be read (the message names the file and the problem)."""


def telemetry_from_csv(path: str | Path) -> list[Sample]:
    """Read a ``telemetry.csv`` (the simulator's render layout; gimbal and position columns may be empty).

    Parsing is the runtime's own (``app.sources.telemetry``), so the fake autopilot replays exactly what
    ``eyeinsky run --telemetry`` would read; here a bad row is an error rather than a skipped line.
    """
    from common.errors import InputError
    from mavlink_bridge.telemetry_files import read_telemetry_csv

    try:
        atts, poss, warnings = read_telemetry_csv(path)
    except InputError as exc:
        raise TelemetryError(str(exc)) from None
    if warnings:
        raise TelemetryError(warnings[0])
    if not atts:
        raise TelemetryError(f"{path}: no telemetry rows")
    by_t = {p.timestamp: p for p in poss}
    return [(a, by_t.get(a.timestamp)) for a in atts]


def telemetry_from_tlog(path: str | Path, system_id: int = 1, component_id: int = 1) -> list[Sample]:
    """ATTITUDE (with the latest gimbal quaternion and position) from a MAVLink .tlog, t from 0
    (``mavlink_bridge.tlog.read_tlog``, its errors as :class:`TelemetryError`)."""
    try:
        return read_tlog(path, system_id, component_id)
    except TlogError as exc:
        raise TelemetryError(str(exc)) from None


def telemetry_from_scenario(name: str, seed: int = 0, rate_hz: float = 50.0) -> list[Sample]:
    """The simulator scenario's telemetry (``sc.telemetry(rate_hz)``)."""
    from sim_fixtures.scenario import get_scenario  # lazy: the simulator is a heavier import

    sc = get_scenario(name, seed=seed)
    return [(a, p) for a, p in sc.telemetry(rate_hz)]


def synthetic_telemetry(duration_s: float = 20.0, rate_hz: float = 50.0) -> list[Sample]:
    """Gentle oscillating attitude with a gimbal at -35 deg pitch over a fixed point (no simulator needed)."""
    from perception.geometry.rotations import gimbal_euler_to_quat

    out: list[Sample] = []
    for k in range(int(duration_s * rate_hz)):
        t = k / rate_hz
        roll, pitch = 0.05 * math.sin(0.7 * t), -0.04 + 0.03 * math.sin(0.5 * t)
        yaw = 0.3 * math.sin(0.2 * t)
        gq = gimbal_euler_to_quat(0.0, math.radians(-35.0) - pitch, 0.0)
        att = Attitude(
            t,
            roll,
            pitch,
            yaw,
            0.035 * math.cos(0.7 * t),
            0.015 * math.cos(0.5 * t),
            0.06 * math.cos(0.2 * t),
            gimbal_q=gq,
            gimbal_frame="body",
        )
        pos = VehiclePosition(t, 47.397742 + 1e-6 * t, 8.545594, 518.0, 30.0, 0.11, 0.0, 0.0)
        out.append((att, pos))
    return out
