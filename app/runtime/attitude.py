"""Sanity gate for attitude before it reaches ego-motion and geometry."""

from __future__ import annotations

import math

from perception.types import Attitude

MAX_RATE_RAD_S = 20.0  # beyond any airframe; a value past this is a corrupt sample, not a manoeuvre
_EPS = 1e-3


def attitude_problem(att: Attitude) -> str | None:
    """Why ``att`` is unusable (NaN, out-of-range angles or rates, degenerate gimbal quaternion), or None."""
    if not att.is_finite():
        return "non-finite value"
    if abs(att.roll) > math.pi + _EPS or abs(att.yaw) > 2 * math.pi + _EPS:
        return f"angle out of range (roll {att.roll:.3g}, yaw {att.yaw:.3g} rad)"
    if abs(att.pitch) > math.pi / 2 + _EPS:
        return f"pitch out of range ({att.pitch:.3g} rad)"
    rates = (att.rollspeed, att.pitchspeed, att.yawspeed)
    if not all(math.isfinite(r) and abs(r) <= MAX_RATE_RAD_S for r in rates):
        return f"absurd angular rate {rates}"
    if att.gimbal_q is not None:
        n = math.sqrt(sum(v * v for v in att.gimbal_q))
        if not (0.5 < n < 1.5):
            return f"gimbal quaternion norm {n:.3g}"
    return None


class AttitudeGate:
    """Passes good attitude through and turns bad attitude into ``None`` (counted, reported once)."""

    def __init__(self, warnings: list[str]) -> None:
        self.rejected = 0
        self._warnings = warnings

    def __call__(self, att: Attitude | None, seq: int) -> Attitude | None:
        if att is None:
            return None
        why = attitude_problem(att)
        if why is None:
            return att
        self.rejected += 1
        if self.rejected == 1:
            self._warnings.append(
                f"frame {seq}: attitude rejected ({why}); running without it for such frames"
            )
        return None
