"""One place that loads pymavlink's MAVLink 2 ``ardupilotmega`` dialect.

pymavlink picks its wire protocol from the ``MAVLINK20`` environment variable at import time;
CAMERA_TRACKING_IMAGE_STATUS (275) and OBSTACLE_DISTANCE_3D (11037) only exist in MAVLink 2, so
the bridge and the fake autopilot both import pymavlink through this module.
"""

from __future__ import annotations

import hashlib
import os

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mavlink2  # noqa: E402

if getattr(mavutil.mavlink, "WIRE_PROTOCOL_VERSION", "1.0") != "2.0":  # imported earlier without MAVLINK20
    os.environ["MAVLINK20"] = "1"
    mavutil.set_dialect("ardupilotmega")

__all__ = ["mavutil", "mavlink2", "connect", "signing_secret", "new_encoder"]


def connect(url: str, source_system: int, source_component: int, udp_client_timeout_s: float = 10.0):
    """Open a pymavlink connection speaking MAVLink 2 (raises OSError/ValueError on failure)."""
    conn = mavutil.mavlink_connection(
        url,
        source_system=source_system,
        source_component=source_component,
        autoreconnect=False,
        retries=0,
        reconnect_delay=0.1,
        # udpin answers every peer it has heard; forget peers silent for this long (a restarted
        # autopilot comes back from a new port, a one-off garbage sender should not stay a client)
        udp_timeout=udp_client_timeout_s,
    )
    if getattr(conn, "WIRE_PROTOCOL_VERSION", "2.0") != "2.0" or not isinstance(conn.mav, mavlink2.MAVLink):
        conn.mav = mavlink2.MAVLink(conn, srcSystem=source_system, srcComponent=source_component)
        conn.mav.robust_parsing = True
        conn.WIRE_PROTOCOL_VERSION = "2.0"
    conn.first_byte = False  # never auto-switch away from MAVLink 2
    return conn


def new_encoder(conn, system_id: int, component_id: int) -> mavlink2.MAVLink:
    """A MAVLink 2 encoder writing to ``conn`` as (system_id, component_id) with its own sequence."""
    enc = mavlink2.MAVLink(conn, srcSystem=system_id, srcComponent=component_id)
    enc.signing = conn.mav.signing  # one signing state (key, timestamp) per link
    return enc


def signing_secret(key: str) -> bytes:
    """32-byte secret from 64 hex characters, else the SHA-256 of the passphrase (MAVProxy's rule)."""
    k = key.strip()
    if len(k) == 64:
        try:
            return bytes.fromhex(k)
        except ValueError:
            pass
    return hashlib.sha256(k.encode("utf-8")).digest()
