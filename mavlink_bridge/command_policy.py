"""Who may command the camera component (TRACK_POINT / TRACK_RECTANGLE / STOP, camera requests).

ArduPilot accepts commands from any system by default; with ``SYSID_ENFORCE=1`` (``MAV_GCS_SYSID``
in newer releases) it accepts only messages from its GCS system id (``SYSID_MYGCS``, 255), RADIO
and RADIO_STATUS excepted, and MAVLink 2 signing is its strong option. We do the same with an
allow-list: by default the vehicle's own system id (its autopilot and companions) and 245-255, the
range ground stations use (QGroundControl 255, MAVProxy 255, Mission Planner 255, the rest of the
range for secondary stations). A sysid is easy to forge on an unsigned link, so the allow-list stops
accidents and casual strangers; with signing on, commands must also be signed (even when
``accept_unsigned`` lets unsigned telemetry in).
"""

from __future__ import annotations

from dataclasses import dataclass

DEFAULT_GCS_SYSIDS = tuple(range(245, 256))


@dataclass(frozen=True)
class CommandPolicy:
    """``allowed`` None: the vehicle's sysid plus :data:`DEFAULT_GCS_SYSIDS`; else exactly those sysids."""

    allowed: tuple[int, ...] | None = None
    require_signed: bool = False

    def refusal(self, src: int, vehicle_sysid: int | None, signed: bool) -> str | None:
        """Why a command from ``src`` is refused (a counter name suffix), or None when it is accepted."""
        if self.require_signed and not signed:
            return "unsigned"
        if self.allowed is not None:
            return None if src in self.allowed else "sysid"
        return None if src == vehicle_sysid or src in DEFAULT_GCS_SYSIDS else "sysid"
