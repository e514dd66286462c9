"""Reject attitude the autopilot cannot have sent before it reaches the buffers.

A finite but absurd value (pitch 1e30) used to enter the attitude buffer, where interpolation turned
it into a plausible-looking attitude that later gates accepted. Each ATTITUDE and gimbal quaternion
is checked against what the message definition allows: angles within [-pi, pi] (pitch within
[-pi/2, pi/2]), body rates within what any airframe's gyros can report, a unit quaternion.
Rejections are counted by reason (the keys of :data:`REASONS`).
"""

from __future__ import annotations

import math

# Beyond the full-scale range of the gyros flight controllers use (2000 deg/s = 34.9 rad/s).
MAX_BODY_RATE_RAD_S = 35.0
QUATERNION_NORM_TOLERANCE = 1e-3
_ANGLE_SLACK = 1e-4  # float32 rounding of values at the limits

REASONS = ("non_finite", "roll_range", "pitch_range", "yaw_range", "rate_range", "quaternion_norm")


def attitude_problem(roll: float, pitch: float, yaw: float, rates: tuple[float, float, float]) -> str | None:
    """Why an ATTITUDE message's values are impossible (one of :data:`REASONS`), or None when plausible."""
    vals = (roll, pitch, yaw, *rates)
    if not all(math.isfinite(v) for v in vals):
        return "non_finite"
    if abs(roll) > math.pi + _ANGLE_SLACK:
        return "roll_range"
    if abs(pitch) > math.pi / 2 + _ANGLE_SLACK:
        return "pitch_range"
    if abs(yaw) > math.pi + _ANGLE_SLACK:
        return "yaw_range"
    if any(abs(r) > MAX_BODY_RATE_RAD_S for r in rates):
        return "rate_range"
    return None


def quaternion_problem(q) -> str | None:
    """Why a quaternion (w, x, y, z) is not a rotation (non-finite, norm off 1 by more than 1e-3), or None."""
    vals = [float(v) for v in q]
    if len(vals) != 4 or not all(math.isfinite(v) for v in vals):
        return "non_finite"
    if abs(math.sqrt(sum(v * v for v in vals)) - 1.0) > QUATERNION_NORM_TOLERANCE:
        return "quaternion_norm"
    return None


def attitude_msg_problem(msg) -> str | None:
    """:func:`attitude_problem` of a pymavlink ATTITUDE message."""
    return attitude_problem(
        float(msg.roll),
        float(msg.pitch),
        float(msg.yaw),
        (float(msg.rollspeed), float(msg.pitchspeed), float(msg.yawspeed)),
    )
