"""Per-link message rates as ArduPilot keeps them: SET_MESSAGE_INTERVAL for one message, and the
legacy REQUEST_DATA_STREAM that sets a whole stream group (``GCS_Common.cpp``
``handle_request_data_stream`` and ``initialise_message_intervals_for_stream``).

A REQUEST_DATA_STREAM rewrites the interval of every message in its group on the link it came
in on, so it silently overrides an earlier SET_MESSAGE_INTERVAL: MAVProxy re-sends
``MAV_DATA_STREAM_ALL`` at 4 Hz every 15 s, and ATTITUDE asked at 50 Hz drops to 4 Hz.
"""

from __future__ import annotations

from mavlink_bridge.mav import mavlink2 as M

# The messages this fake streams, by the group ArduPilot files them under (GCS_MAVLink streams).
STREAM_GROUPS: dict[str, tuple[int, ...]] = {
    "POSITION": (M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,),
    "EXTRA1": (M.MAVLINK_MSG_ID_ATTITUDE,),
    "EXTRA3": (
        M.MAVLINK_MSG_ID_SYSTEM_TIME,
        M.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS,
        M.MAVLINK_MSG_ID_DISTANCE_SENSOR,
    ),
    "ADSB": (M.MAVLINK_MSG_ID_ADSB_VEHICLE,),  # no MAV_DATA_STREAM id: only ALL (or SRn_ADSB) sets it
}
_BY_DATA_STREAM = {
    M.MAV_DATA_STREAM_POSITION: "POSITION",
    M.MAV_DATA_STREAM_EXTRA1: "EXTRA1",
    M.MAV_DATA_STREAM_EXTRA3: "EXTRA3",
}


def groups_for(req_stream_id: int) -> tuple[str, ...]:
    """The stream groups a REQUEST_DATA_STREAM ``req_stream_id`` sets (ALL: every group; PARAMS is
    never touched and this fake has none)."""
    if req_stream_id == M.MAV_DATA_STREAM_ALL:
        return tuple(STREAM_GROUPS)
    g = _BY_DATA_STREAM.get(req_stream_id)
    return () if g is None else (g,)


def apply_request_data_stream(
    rates: dict[int, float], req_stream_id: int, rate_hz: int, start_stop: int
) -> bool:
    """Set ``rates`` (message id -> Hz, one link) as ArduPilot does; False when ignored."""
    if start_stop not in (0, 1):
        return False  # ArduPilot returns without a change
    hz = float(rate_hz) if start_stop == 1 else 0.0
    groups = groups_for(req_stream_id)
    for g in groups:
        for mid in STREAM_GROUPS[g]:
            rates[mid] = hz
    return bool(groups)
