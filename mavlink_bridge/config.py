"""``MavlinkConfig``: the MAVLink link to the autopilot and what the bridge sends on it."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, SecretStr, field_validator, model_validator

from common.config_loading import StrictModel
from mavlink_bridge.secrets import ENV_SIGNING_KEY, resolve_signing_key

GimbalFrameMode = Literal["body", "earth", "earth_yaw_vehicle", "flags"]


class MavlinkConfig(StrictModel):
    """MAVLink bridge settings (section ``mavlink`` of the app config).

    ``url`` is a pymavlink connection string: ``udpin:127.0.0.1:14551`` (listen, what ArduPilot's
    ``--out udp:...`` talks to), ``udpout:HOST:PORT``, ``tcp:HOST:PORT`` (SITL serves 5760),
    ``/dev/ttyUSB0,921600`` (serial). ``None`` disables the bridge.
    """

    url: str | None = Field(None, description="pymavlink URL; None disables MAVLink")
    system_id: int | None = Field(
        None,
        ge=1,
        le=255,
        description="our (= the vehicle's) system id; None: take it from the autopilot heartbeat",
    )
    onboard_component_id: int = Field(191, ge=1, le=255, description="MAV_COMP_ID_ONBOARD_COMPUTER")
    camera_component_id: int = Field(
        100, ge=100, le=105, description="MAV_COMP_ID_CAMERA..CAMERA6 (QGC needs 100-105)"
    )
    autopilot_component_id: int = Field(
        1,
        ge=1,
        le=255,
        description="autopilot's component id until its heartbeat says otherwise (1: MAV_COMP_ID_AUTOPILOT1)",
    )
    # in: rates the bridge asks for with MAV_CMD_SET_MESSAGE_INTERVAL (0 leaves the stream alone)
    attitude_rate_hz: float = Field(
        50.0, ge=0.0, le=400.0, description="ATTITUDE stream rate asked for, Hz (0: leave it alone)"
    )
    gimbal_rate_hz: float = Field(
        20.0,
        ge=0.0,
        le=400.0,
        description="GIMBAL_DEVICE_ATTITUDE_STATUS stream rate asked for, Hz (0: leave it alone)",
    )
    position_rate_hz: float = Field(
        10.0,
        ge=0.0,
        le=100.0,
        description="GLOBAL_POSITION_INT stream rate asked for, Hz (0: leave it alone)",
    )
    system_time_rate_hz: float = Field(
        1.0, ge=0.0, le=10.0, description="SYSTEM_TIME stream rate asked for, Hz (0: leave it alone)"
    )
    command_ack_timeout_s: float = Field(
        0.5, gt=0.0, le=10.0, description="seconds to wait for a COMMAND_ACK before resending"
    )
    command_retries: int = Field(5, ge=0, le=50, description="resends after the first try without an ACK")
    timesync_interval_s: float = Field(
        1.0, gt=0.0, le=60.0, description="seconds between TIMESYNC requests (clock offset to the autopilot)"
    )
    gimbal_frame: GimbalFrameMode = Field(
        "body",
        description="how GIMBAL_DEVICE_ATTITUDE_STATUS.q composes with the vehicle attitude: 'body' "
        "(ArduPilot servo mounts, verified on SITL whatever the flags say), 'earth', 'earth_yaw_vehicle', "
        "or 'flags' (trust GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME / _YAW_IN_EARTH_FRAME)",
    )
    gimbal_max_age_s: float = Field(
        0.5, gt=0.0, description="older gimbal samples are not attached to attitude"
    )
    gcs_url: str | None = Field(
        None,
        description="second endpoint straight to the ground station (e.g. udpout:GCS_IP:14550) for the "
        "messages in gcs_messages, which ArduPilot does not forward (ADSB_VEHICLE); None: off",
    )
    gcs_messages: list[str] = Field(
        ["ADSB_VEHICLE"], description="MAVLink message names copied to gcs_url (our outgoing ones)"
    )
    # out
    heartbeat_interval_s: float = Field(1.0, gt=0.0, le=10.0, description="seconds between our HEARTBEATs")
    tracking_status_idle_interval_s: float = Field(
        1.0, gt=0.0, description="IDLE CAMERA_TRACKING_IMAGE_STATUS period"
    )
    auto_primary: bool = Field(True, description="without a TRACK command, report the best confirmed track")
    send_adsb: bool = Field(
        False, description="ADSB_VEHICLE per geolocated target: can trigger avoidance, opt-in"
    )
    adsb_rate_hz: float = Field(2.0, gt=0.0, le=50.0, description="per target")
    adsb_icao_base: int = Field(
        0xE00000,
        ge=0,
        le=0xFFFFFF - 0xFFFF,
        description="ICAO address of track 0 in ADSB_VEHICLE; a target's is this + its track id mod 65535",
    )
    adsb_max_range_m: float = Field(
        10000.0,
        gt=0.0,
        description="targets estimated farther are withheld (counted as range_implausible); "
        "ArduPilot's ADSB list radius is 10 km",
    )
    send_obstacle_distance_3d: bool = Field(
        False, description="OBSTACLE_DISTANCE_3D per ranged target, opt-in"
    )
    # A range is the target's class size over its angular size: too wide a spread (class uncertain or
    # not locked yet, perception/geometry/range_mixture.py) is no position to avoid or to show as
    # traffic. Such targets still go out with their spread on Zenoh and in tracks.jsonl.
    max_range_sigma_rel: float = Field(
        0.6,
        gt=0.0,
        description="OBSTACLE_DISTANCE_3D only for targets whose range 1-sigma is at most this "
        "fraction of the range (skipped ones are counted: targets_range_too_uncertain)",
    )
    # A traffic report is read for where the traffic is and that it is there; a locked class's range
    # keeps that class's own size spread (an airplane's box cannot tell a light aircraft from an
    # airliner: 1-sigma ~0.7), while an unsettled class mixes priors 60x apart (1-sigma ~0.9 and up).
    # The traffic gate sits between the two; obstacle avoidance acts on the distance and keeps the
    # tighter one.
    adsb_max_range_sigma_rel: float | None = Field(
        0.8,
        gt=0.0,
        description="ADSB_VEHICLE only for targets whose range 1-sigma is at most this fraction of the "
        "range (null: max_range_sigma_rel; skipped ones are counted: targets_range_too_uncertain)",
    )
    obstacle_min_distance_m: float = Field(
        1.0, ge=0.0, description="OBSTACLE_DISTANCE_3D min_distance, m; nearer targets are not sent"
    )
    obstacle_max_distance_m: float = Field(
        655.0,
        gt=0.0,
        le=655.0,
        description="OBSTACLE_DISTANCE_3D max_distance; farther targets are not sent. At most 655 m: "
        "ArduPilot repacks it into DISTANCE_SENSOR as uint16 centimetres (more wraps around)",
    )
    obstacle_clear_interval_s: float = Field(
        0.2,
        ge=0.0,
        le=0.45,
        description="send an empty OBSTACLE_DISTANCE_3D when no obstacle went out for this long (ArduPilot "
        "times proximity out after 0.5 s; with PRX1_TYPE=2 arming needs data); 0 disables",
    )
    statustext: bool = Field(True, description="announce each new drone track with a STATUSTEXT")
    statustext_min_interval_s: float = Field(
        5.0, ge=0.0, description="seconds between two STATUSTEXT announcements (more are suppressed)"
    )
    named_value_rate_hz: float = Field(1.0, ge=0.0, le=50.0, description="0 disables NAMED_VALUE_FLOAT")
    # camera protocol v2
    camera_vendor: str = Field(
        "EyeInSky", max_length=31, description="vendor name in CAMERA_INFORMATION (at most 31 characters)"
    )
    camera_model: str = Field(
        "tracker", max_length=31, description="model name in CAMERA_INFORMATION (at most 31 characters)"
    )
    video_stream_url: str | None = Field(None, description="advertised in VIDEO_STREAM_INFORMATION when set")
    video_stream_thermal: bool = Field(
        False, description="advertise the video stream as thermal in VIDEO_STREAM_INFORMATION"
    )
    camera_pixel_pitch_um: float = Field(
        3.0,
        gt=0.0,
        le=100.0,
        description="sensor pixel pitch: scales the focal length and sensor size CAMERA_INFORMATION "
        "reports (the intrinsics fix only their ratio to the image size)",
    )
    # security
    signing_key: SecretStr | None = Field(
        None,
        description="MAVLink 2 signing: 64 hex chars, or a passphrase (SHA-256 of it, like MAVProxy); "
        f"masked in every dump. Prefer signing_key_file or ${ENV_SIGNING_KEY}",
    )
    signing_key_file: str | None = Field(
        None, description="file holding the signing key (chmod 600); instead of an inline signing_key"
    )
    signing_link_id: int = Field(
        0, ge=0, le=255, description="MAVLink 2 signing link id of our messages, 0-255"
    )
    accept_unsigned: bool = Field(
        False, description="with signing on, still accept unsigned incoming messages"
    )
    command_allowed_sysids: list[int] | None = Field(
        None,
        description="systems whose camera commands are obeyed; null: the vehicle's own sysid and the "
        "GCS range 245-255 (with signing on, commands must also be signed)",
    )
    vehicle_adopt_heartbeats: int = Field(
        3, ge=1, le=20, description="with system_id null: autopilot heartbeats needed to adopt a sysid"
    )
    vehicle_adopt_window_s: float = Field(
        3.5, gt=0.0, le=60.0, description="... within this many seconds (autopilots send 1 Hz)"
    )
    # robustness
    link_timeout_s: float = Field(3.0, gt=0.0, description="no autopilot heartbeat for this long: link down")
    reconnect_interval_s: float = Field(
        1.0, gt=0.0, le=60.0, description="seconds between tries to reopen a failed link"
    )
    output_queue_size: int = Field(8, ge=1, le=1024, description="frames queued for sending; oldest dropped")

    @model_validator(mode="before")
    @classmethod
    def _key_from_file_or_env(cls, data: Any) -> Any:
        return resolve_signing_key(data) if isinstance(data, dict) else data

    @field_validator("signing_key")
    @classmethod
    def _key_not_empty(cls, v: SecretStr | None) -> SecretStr | None:
        if v is not None and not v.get_secret_value().strip():
            raise ValueError("signing_key must not be empty (use null to disable signing)")
        return v

    @field_validator("gcs_messages")
    @classmethod
    def _known_messages(cls, v: list[str]) -> list[str]:
        from mavlink_bridge.mav import mavlink2

        bad = [n for n in v if not hasattr(mavlink2, f"MAVLINK_MSG_ID_{n}")]
        if bad:
            raise ValueError(f"unknown MAVLink message name(s) {', '.join(bad)}")
        return v

    @model_validator(mode="after")
    def _gcs_needs_the_autopilot_link(self) -> MavlinkConfig:
        # The GCS endpoint carries copies of what the autopilot link sends; alone it would be
        # accepted and stay silent, which a user cannot tell from a broken ground station.
        if self.gcs_url is not None and self.url is None:
            raise ValueError(
                "gcs_url (--mavlink-gcs) copies the autopilot link's ADSB_VEHICLE to the ground "
                "station, so it needs url (--mavlink) too"
            )
        return self

    @field_validator("url", "gcs_url")
    @classmethod
    def _url_shape(cls, v: str | None) -> str | None:
        if v is None:
            return v
        v = v.strip()
        if not v:
            return None
        if v.startswith(("udp:", "udpin:", "udpout:", "udpbcast:", "tcp:", "tcpin:")):
            host_port = v.split(":", 1)[1]
            host, _, port = host_port.rpartition(":")
            if not host or not port.isdigit():
                raise ValueError(f"expected PREFIX:HOST:PORT, got {v!r}")
        return v
