"""The fake autopilot's historical entry point: everything lives in :mod:`sim_fixtures.autopilot`.

``eyeinsky sim autopilot ...`` and ``python -m sim_fixtures.fake_autopilot ...`` run its command line.
"""

from __future__ import annotations

from sim_fixtures.autopilot.cli import (
    GIMBAL_FLAGS_MAX,
    MAX_RATE_HZ,
    add_arguments,
    load_samples,
    main,
    parse_params,
    run_from_args,
    validate_args,
)
from sim_fixtures.autopilot.fake import ARDUPILOT_GIMBAL_FLAGS, FakeAutopilot, SentAttitude
from sim_fixtures.autopilot.providers import (
    TelemetryError,
    synthetic_telemetry,
    telemetry_from_csv,
    telemetry_from_scenario,
    telemetry_from_tlog,
)

__all__ = [
    "ARDUPILOT_GIMBAL_FLAGS",
    "GIMBAL_FLAGS_MAX",
    "MAX_RATE_HZ",
    "FakeAutopilot",
    "SentAttitude",
    "TelemetryError",
    "add_arguments",
    "load_samples",
    "main",
    "parse_params",
    "run_from_args",
    "synthetic_telemetry",
    "telemetry_from_csv",
    "telemetry_from_scenario",
    "telemetry_from_tlog",
    "validate_args",
]

if __name__ == "__main__":
    raise SystemExit(main())
