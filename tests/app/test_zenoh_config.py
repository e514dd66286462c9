"""ZenohConfig: loopback-only defaults, endpoint and key validation, the zenoh.Config it builds."""

from __future__ import annotations

import json

import pytest

from app.config_loading import validate
from app.errors import ConfigError
from app.sinks.zenoh_config import ZenohConfig, session_config


def test_defaults_stay_on_loopback_without_multicast():
    cfg = ZenohConfig()
    assert cfg.mode == "peer"
    assert cfg.multicast_scouting is False
    assert cfg.connect == []
    assert all("127.0.0.1" in ep for ep in cfg.listen)
    assert cfg.enabled is False  # network output is opt-in


def _get(conf, key):
    return json.loads(conf.get_json(key))


def test_session_config_overrides_zenoh_network_defaults():
    conf = session_config("client", ["tcp/127.0.0.1:7447"], [], False)
    # zenoh's own defaults would listen on tcp/[::]:0 and scout on 224.0.0.224
    assert _get(conf, "mode") == "client"
    assert _get(conf, "connect/endpoints") == ["tcp/127.0.0.1:7447"]
    assert _get(conf, "listen/endpoints") == []
    assert _get(conf, "scouting/multicast/enabled") is False
    conf = session_config("peer", [], ["tcp/127.0.0.1:7448"], True)
    assert _get(conf, "scouting/multicast/enabled") is True
    assert _get(conf, "listen/endpoints") == ["tcp/127.0.0.1:7448"]


@pytest.mark.parametrize(
    "data, key",
    [
        ({"listen": ["127.0.0.1:7447"]}, "listen"),
        ({"connect": ["tcpx/127.0.0.1:7447"]}, "connect"),
        ({"mode": "server"}, "mode"),
        ({"key_prefix": "eyeinsky/*"}, "key_prefix"),
        ({"key_prefix": "eyeinsky//uav"}, "key_prefix"),
        ({"video_jpeg_quality": 101}, "video_jpeg_quality"),
        ({"status_rate_hz": 0}, "status_rate_hz"),
        ({"multicast": True}, "multicast"),
    ],
)
def test_bad_values_name_the_key(data, key):
    with pytest.raises(ConfigError) as exc:
        validate(data, ZenohConfig, "cfg.yaml")
    msg = str(exc.value)
    assert f"cfg.yaml: {key}" in msg and "\n" not in msg


def test_prefix_substitutes_vehicle_and_rejects_bad_vehicle_names():
    cfg = ZenohConfig(key_prefix="fleet/{vehicle}/eyeinsky")
    assert cfg.prefix_for("uav7") == "fleet/uav7/eyeinsky"
    with pytest.raises(ValueError):
        cfg.prefix_for("uav/*")
