"""A fake ArduPilot Copter for tests and demos without SITL (``eyeinsky sim autopilot``).

``fake``: the autopilot and its links; ``routing``: ArduPilot's forwarding rules between links;
``streams``: per-link rates (SET_MESSAGE_INTERVAL vs REQUEST_DATA_STREAM); ``vehicle``: params,
ADS-B list, proximity and the arming check; ``mavproxy``: MAVProxy's forwarding; ``providers``:
the telemetry it replays; ``cli``: its command line.
"""

from sim_fixtures.autopilot.fake import ARDUPILOT_GIMBAL_FLAGS, FakeAutopilot, SentAttitude
from sim_fixtures.autopilot.mavproxy import FakeMavProxy
from sim_fixtures.autopilot.providers import (
    TelemetryError,
    synthetic_telemetry,
    telemetry_from_csv,
    telemetry_from_scenario,
    telemetry_from_tlog,
)

__all__ = [
    "ARDUPILOT_GIMBAL_FLAGS",
    "FakeAutopilot",
    "FakeMavProxy",
    "SentAttitude",
    "TelemetryError",
    "synthetic_telemetry",
    "telemetry_from_csv",
    "telemetry_from_scenario",
    "telemetry_from_tlog",
]
