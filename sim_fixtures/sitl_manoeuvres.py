"""The manoeuvres ``python -m sim_fixtures.sitl_record`` flies, one named script each.

Each is what an operator flies with a companion computer's commands, written down before any tracker
ran on the result: yaw through CONDITION_YAW or a velocity setpoint's yaw rate, the gimbal through
DO_GIMBAL_MANAGER_PITCHYAW angles (a preset) or rates (a joystick). Every script runs in GUIDED, at
altitude, from a hover, and ends in a hover. Durations are vehicle time (the log's ``time_boot_ms``),
so a loaded machine that slows SITL down does not change what was flown.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol


class Operator(Protocol):
    """What a manoeuvre script may do (``sim_fixtures.sitl_record.Companion`` implements it)."""

    def hold(self, seconds: float) -> None:
        """Keep the current commands for ``seconds`` of vehicle time."""

    def yaw(self, angle_deg: float, rate_deg_s: float, direction: int) -> None:
        """MAV_CMD_CONDITION_YAW, relative: turn ``angle_deg`` at ``rate_deg_s`` (1 cw, -1 ccw)."""

    def wait_yaw_reached(self, timeout_s: float) -> None:
        """Until the last CONDITION_YAW's heading is reached and the turn has stopped."""

    def fly(self, v_north: float, v_east: float, yaw_rate_deg_s: float, seconds: float) -> None:
        """Velocity (m/s, level) and yaw-rate setpoints, re-sent at 10 Hz for ``seconds``."""

    def gimbal_angle(self, pitch_deg: float, yaw_deg: float) -> None:
        """DO_GIMBAL_MANAGER_PITCHYAW to an angle (yaw relative to the vehicle's nose)."""

    def gimbal_rate(self, pitch_deg_s: float, yaw_deg_s: float) -> None:
        """DO_GIMBAL_MANAGER_PITCHYAW rates (yaw relative to the vehicle), kept until the next one."""


def fast_yaw(op: Operator) -> None:
    """Sustained fast yaw, 75-90 deg/s, back and forth over +-150 deg with short hovers between
    the turns; then the same while translating at 6 m/s north and back south."""
    op.gimbal_angle(-20.0, 0.0)  # the camera near the horizon, the mount following the nose
    op.hold(1.5)
    for angle, rate, direction in ((150, 75, 1), (300, 90, -1), (300, 90, 1), (150, 75, -1)):
        op.yaw(angle, rate, direction)
        op.wait_yaw_reached(timeout_s=angle / rate + 5.0)
        op.hold(2.0)
    for v_north in (6.0, -6.0):
        for yaw_rate, seconds in ((75.0, 2.0), (-75.0, 4.0), (75.0, 2.0)):
            op.fly(v_north, 0.0, yaw_rate, seconds)
        op.fly(0.0, 0.0, 0.0, 2.0)  # brake and hover before the way back
    op.hold(1.0)


def gimbal_sweep(op: Operator) -> None:
    """A smooth joystick sweep of the gimbal in pitch and yaw (body-relative) while the vehicle
    turns slowly (8 deg/s, 120 deg and back), with a fast pan (60 deg/s) each way."""
    op.gimbal_angle(-45.0, 0.0)
    op.hold(1.5)
    op.yaw(120, 8, 1)
    op.gimbal_rate(4.0, 15.0)  # up and to the right
    op.hold(5.0)
    op.gimbal_rate(-4.0, -15.0)  # down and across to the left
    op.hold(10.0)
    op.gimbal_rate(4.0, 0.0)  # back up
    op.hold(5.0)
    op.gimbal_rate(0.0, 0.0)
    op.hold(1.5)
    op.gimbal_rate(0.0, 60.0)  # fast pan to the right
    op.hold(2.5)
    op.gimbal_rate(0.0, 0.0)
    op.hold(1.5)
    op.yaw(120, 8, -1)
    op.gimbal_rate(0.0, -60.0)  # fast pan back to the left
    op.hold(2.5)
    op.gimbal_rate(0.0, 0.0)
    op.hold(1.5)
    op.gimbal_rate(3.0, 15.0)  # slowly back to the middle
    op.hold(5.0)
    op.gimbal_rate(0.0, 0.0)
    op.gimbal_angle(-45.0, 0.0)
    op.wait_yaw_reached(timeout_s=20.0)
    op.hold(2.0)


MANOEUVRES: dict[str, Callable[[Operator], None]] = {"fast_yaw": fast_yaw, "gimbal_sweep": gimbal_sweep}
# The log each manoeuvre is written to (after a_hover, b_yaw_sweep and c_square_land).
LOG_NAMES: dict[str, str] = {"fast_yaw": "d_fast_yaw", "gimbal_sweep": "e_gimbal_sweep"}
