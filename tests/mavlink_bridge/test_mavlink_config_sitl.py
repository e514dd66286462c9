"""Config keys of the SITL wiring: the GCS endpoint and the obstacle range ArduPilot can hold."""

from __future__ import annotations

import pytest

from app.cli import build_parser
from app.commands.run import cli_overrides
from app.config import load_app_config
from app.errors import ConfigError


def test_mavlink_gcs_flag_sets_the_second_endpoint():
    args = build_parser().parse_args(
        ["run", "--mavlink", "tcp:127.0.0.1:5762", "--mavlink-gcs", "udpout:127.0.0.1:14550"]
    )
    cfg = load_app_config(overrides=cli_overrides(args))
    assert cfg.mavlink.url == "tcp:127.0.0.1:5762" and cfg.mavlink.gcs_url == "udpout:127.0.0.1:14550"
    assert cfg.mavlink.gcs_messages == ["ADSB_VEHICLE"]


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("gcs_messages", ["ADSB_VEHICLE", "NOPE"], "NOPE"),
        ("gcs_url", "udpout:nohost", "gcs_url"),
        ("obstacle_max_distance_m", 2000.0, "obstacle_max_distance_m"),
    ],
)
def test_bad_values_name_their_key(key, value, match):
    with pytest.raises(ConfigError, match=match):
        load_app_config(overrides={"mavlink": {key: value}})


def test_a_gcs_endpoint_without_the_autopilot_link_is_one_clear_error():
    # Alone it would be accepted and send nothing: the bridge only starts with the autopilot link.
    args = build_parser().parse_args(["run", "--mavlink-gcs", "udpout:127.0.0.1:14550"])
    with pytest.raises(ConfigError, match=r"gcs_url \(--mavlink-gcs\).*needs url \(--mavlink\)"):
        load_app_config(overrides=cli_overrides(args))
