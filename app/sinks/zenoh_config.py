"""Configuration of the Zenoh sink (the ``zenoh:`` section of the app config).

Defaults keep all traffic on loopback: peer mode, listening on ``tcp/127.0.0.1:7447``, no multicast
scouting. A ground station on another host needs explicit ``listen``/``connect`` endpoints (or a
router); multicast scouting is opt-in because it sends to 224.0.0.224 on every interface.
"""

from __future__ import annotations

import re
from typing import Literal

from pydantic import Field, field_validator, model_validator

from app.config_loading import StrictModel
from app.sinks.zenoh_security import tls_problem

# protocol/address[#config]; the protocols zenoh 1.x ships in its default build.
_ENDPOINT_RE = re.compile(r"^(tcp|udp|tls|quic|ws|unixsock-stream|unixpipe|serial|vsock)/[^\s]+$")
# A key expression prefix without wildcards or empty chunks; ``{vehicle}`` is filled at open().
_PREFIX_RE = re.compile(r"^[A-Za-z0-9_\-.{}]+(/[A-Za-z0-9_\-.{}]+)*$")


def check_endpoints(v: list[str]) -> list[str]:
    """Raise ValueError unless every entry looks like a zenoh endpoint (protocol/address)."""
    for ep in v:
        if not _ENDPOINT_RE.match(ep):
            raise ValueError(f"not a zenoh endpoint like tcp/127.0.0.1:7447: {ep!r}")
    return v


class ZenohConfig(StrictModel):
    """Zenoh session and publication settings."""

    enabled: bool = Field(
        False, description="open a Zenoh session and publish (network output is opt-in: off, none is opened)"
    )
    required: bool = Field(
        False,
        description="true: failing to open the session stops the run with an error; false: warn, run without",
    )
    mode: Literal["peer", "client", "router"] = Field(
        "peer", description="Zenoh session mode: 'peer', 'client' (through a router) or 'router'"
    )
    connect: list[str] = Field(
        default_factory=list, description="endpoints to connect to, e.g. tcp/192.168.1.10:7447"
    )
    listen: list[str] = Field(
        default_factory=lambda: ["tcp/127.0.0.1:7447"],
        description="endpoints to listen on (default: loopback only)",
    )
    multicast_scouting: bool = Field(
        False, description="find peers by multicast (sends to 224.0.0.224 on every interface; opt-in)"
    )
    key_prefix: str = Field(
        "eyeinsky/{vehicle}", description="key expression every topic goes under ({vehicle}: runtime.vehicle)"
    )
    publish_tracks: bool = Field(True, description="publish each frame's tracks on <prefix>/tracks")
    publish_detections: bool = Field(
        True, description="publish each frame's detections on <prefix>/detections"
    )
    tracks_include_detections: bool = Field(
        False, description="tracks messages carry the frame's detections too, as in tracks.jsonl"
    )
    status_rate_hz: float = Field(1.0, gt=0.0, le=50.0, description="rate of <prefix>/status messages, Hz")
    video: bool = Field(False, description="publish the annotated frame as JPEG on <prefix>/video")
    video_max_fps: float = Field(5.0, gt=0.0, le=60.0, description="most video frames published per second")
    video_jpeg_quality: int = Field(70, ge=10, le=100, description="JPEG quality of the video frames, 10-100")
    video_max_width: int = Field(
        640, ge=32, description="wider frames are downscaled to this width (pixels) before encoding"
    )
    liveliness: bool = Field(
        True, description="hold a liveliness token <prefix>/alive while the sink is open"
    )
    queryables: bool = Field(True, description="answer queries on <prefix>/tracks/latest and <prefix>/config")
    queue_size: int = Field(
        64,
        ge=1,
        le=10000,
        description="messages queued for the publisher thread; the oldest is dropped when full",
    )
    express: bool = Field(True, description="send each message at once, without batching (lower latency)")
    # security (docs/ZENOH.md "Security"): TLS on tls/ endpoints, access control
    tls_certificate_file: str | None = Field(None, description="PEM certificate of a tls/ listener")
    tls_private_key_file: str | None = Field(None, description="PEM private key of a tls/ listener")
    tls_root_ca_file: str | None = Field(
        None, description="PEM CA that signs the peers' certificates (connecting to tls/, or tls_mtls)"
    )
    tls_mtls: bool = Field(
        False, description="tls/ listener demands a client certificate signed by tls_root_ca_file"
    )
    access_control: bool = Field(
        False,
        description="deny by default; allow acl_key_exprs to peers on acl_interfaces / acl_cert_common_names",
    )
    acl_key_exprs: list[str] = Field(
        default_factory=lambda: ["{prefix}/**"],
        description="key expressions peers may use ({prefix}: key_prefix)",
    )
    acl_interfaces: list[str] = Field(
        default_factory=lambda: ["lo"],
        description="network interfaces whose peers are allowed (lo: loopback)",
    )
    acl_cert_common_names: list[str] = Field(
        default_factory=list, description="with mTLS: certificate common names that are allowed"
    )

    @field_validator("connect", "listen")
    @classmethod
    def _endpoints(cls, v: list[str]) -> list[str]:
        return check_endpoints(v)

    @field_validator("key_prefix")
    @classmethod
    def _prefix(cls, v: str) -> str:
        if not _PREFIX_RE.match(v):
            raise ValueError(
                "key_prefix must be slash-separated chunks without wildcards, e.g. eyeinsky/{vehicle}"
            )
        return v

    @model_validator(mode="after")
    def _tls_complete(self) -> ZenohConfig:
        why = tls_problem(
            self.listen,
            self.connect,
            self.tls_certificate_file,
            self.tls_private_key_file,
            self.tls_root_ca_file,
            self.tls_mtls,
        )
        if why is not None:
            raise ValueError(why)
        return self

    def prefix_for(self, vehicle: str) -> str:
        """The key prefix with ``{vehicle}`` substituted."""
        prefix = self.key_prefix.replace("{vehicle}", vehicle)
        if not _PREFIX_RE.match(prefix) or "{" in prefix or "}" in prefix:
            raise ValueError(f"key prefix {prefix!r} (vehicle {vehicle!r}) is not a valid key expression")
        return prefix


def session_config(
    mode: str, connect: list[str], listen: list[str], multicast_scouting: bool
):  # -> zenoh.Config (imported lazily so a missing zenoh only degrades the sink)
    """Build a ``zenoh.Config`` from explicit settings; nothing is left to zenoh's network defaults.

    Zenoh's own defaults listen on every interface (``tcp/[::]:0``) and scout by multicast; both are
    overridden here so the session only uses what the caller asked for.
    """
    import json

    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(mode))
    conf.insert_json5("connect/endpoints", json.dumps(list(connect)))
    conf.insert_json5("listen/endpoints", json.dumps(list(listen)))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(bool(multicast_scouting)))
    return conf
