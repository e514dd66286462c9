"""``eyeinsky sim autopilot``: the fake autopilot's command line (also ``python -m
sim_fixtures.fake_autopilot``)."""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

from mavlink_bridge.mav import mavlink2 as M
from mavlink_bridge.tlog import Sample
from sim_fixtures.autopilot.fake import ARDUPILOT_GIMBAL_FLAGS, FakeAutopilot
from sim_fixtures.autopilot.providers import (
    TelemetryError,
    synthetic_telemetry,
    telemetry_from_csv,
    telemetry_from_scenario,
    telemetry_from_tlog,
)
from sim_fixtures.autopilot.vehicle import DEFAULT_PARAMS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``eyeinsky sim autopilot`` (and ``python -m sim_fixtures.fake_autopilot``)."""
    parser.add_argument(
        "--url",
        default="udpout:127.0.0.1:14551",
        help="pymavlink URL to serve on (default udpout:127.0.0.1:14551, what "
        "'eyeinsky run --mavlink udpin:127.0.0.1:14551' listens on)",
    )
    src = parser.add_mutually_exclusive_group()
    src.add_argument("--scenario", help="simulator scenario name (e.g. M2)")
    src.add_argument("--csv", type=Path, help="telemetry.csv to replay")
    src.add_argument("--tlog", type=Path, help="MAVLink .tlog to replay (system 1 component 1 traffic)")
    parser.add_argument("--seed", type=int, default=0, help="scenario seed")
    parser.add_argument(
        "--rate-hz", type=float, default=50.0, help="ATTITUDE rate before any interval request"
    )
    parser.add_argument("--sysid", type=int, default=1, help="system id (default 1)")
    parser.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    parser.add_argument("--no-loop", action="store_true", help="hold the last sample instead of looping")
    parser.add_argument(
        "--gimbal-flags",
        type=int,
        default=ARDUPILOT_GIMBAL_FLAGS,
        help="GIMBAL_DEVICE_ATTITUDE_STATUS flags (default 44, like ArduPilot)",
    )
    parser.add_argument(
        "--serial",
        action="append",
        default=[],
        metavar="URL",
        help="another autopilot link (SITL SERIAL1, SERIAL2...: e.g. tcpin:127.0.0.1:5762 for the "
        "companion); the fake routes between its links as ArduPilot does (repeatable)",
    )
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help=f"autopilot parameter at boot, one of {', '.join(DEFAULT_PARAMS)} (repeatable), "
        "e.g. --param PRX1_TYPE=2",
    )


def load_samples(args: argparse.Namespace) -> list[Sample]:
    """The telemetry the options select (synthetic when no source is given)."""
    if getattr(args, "csv", None):
        return telemetry_from_csv(args.csv)
    if getattr(args, "tlog", None):
        return telemetry_from_tlog(args.tlog)
    if getattr(args, "scenario", None):
        return telemetry_from_scenario(args.scenario, seed=args.seed, rate_hz=max(50.0, args.rate_hz))
    return synthetic_telemetry(rate_hz=max(50.0, args.rate_hz))


MAX_RATE_HZ = 1000.0  # above any real stream; bounds the sample table built from the rate
GIMBAL_FLAGS_MAX = 2**16 - 1  # GIMBAL_DEVICE_ATTITUDE_STATUS.flags is a uint16_t
# pymavlink URL forms that carry a host:port (the port must fit in 16 bits, 0 is not servable).
_NET_URL_PREFIXES = ("udp:", "udpin:", "udpout:", "udpbcast:", "tcp:", "tcpin:")


def _check_url(url: str) -> None:
    """Reject ``--url`` values that would only fail later, inside the streaming thread."""
    from common.errors import ConfigError

    prefix = next((p for p in _NET_URL_PREFIXES if url.startswith(p)), None)
    if prefix is None:
        # Anything else pymavlink opens as a serial device or a log *file* (not a link to serve).
        if url.startswith("/dev/") or url.upper().startswith("COM"):
            return
        raise ConfigError(
            f"--url must be udpout:, udpin:, udp:, udpbcast:, tcp: or tcpin:HOST:PORT or a serial device, "
            f"got {url!r}"
        )
    host, sep, port = url[len(prefix) :].rpartition(":")
    if not sep or not host or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise ConfigError(f"--url needs HOST:PORT with a port in 1..65535, got {url!r}")


def validate_args(args: argparse.Namespace) -> None:
    """Check the options up front so a bad value is one clear error, never a thread traceback."""
    from common.errors import ConfigError

    rate = args.rate_hz
    if not (math.isfinite(rate) and 0 < rate <= MAX_RATE_HZ):
        raise ConfigError(f"--rate-hz must be in (0, {MAX_RATE_HZ:g}] Hz, got {rate}")
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise ConfigError(f"--duration must be a finite number of seconds > 0, got {args.duration}")
    for flag, attr in (("--sysid", "sysid"), ("--compid", "compid")):
        v = getattr(args, attr, None)  # --compid is not an option today; checked if one is added
        if v is not None and not 1 <= v <= 255:
            raise ConfigError(f"{flag} must be in 1..255 (a MAVLink id byte, 0 is broadcast), got {v}")
    if not 0 <= args.gimbal_flags <= GIMBAL_FLAGS_MAX:
        raise ConfigError(
            f"--gimbal-flags must be in 0..{GIMBAL_FLAGS_MAX} (uint16), got {args.gimbal_flags}"
        )
    if args.seed < 0:
        raise ConfigError(f"--seed must be >= 0, got {args.seed}")
    _check_url(args.url)
    for u in getattr(args, "serial", None) or []:
        _check_url(u)
    parse_params(getattr(args, "param", None) or [])


def parse_params(items: list[str]) -> dict[str, float]:
    """``NAME=VALUE`` options as a parameter dict (one clear error for a bad one)."""
    from common.errors import ConfigError

    out: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip().upper()
        if not sep or name not in DEFAULT_PARAMS:
            raise ConfigError(
                f"--param must be NAME=VALUE with NAME one of {', '.join(DEFAULT_PARAMS)}, got {item!r}"
            )
        try:
            out[name] = float(value)
        except ValueError:
            raise ConfigError(f"--param {name}: {value!r} is not a number") from None
        if not math.isfinite(out[name]):
            raise ConfigError(f"--param {name}: {value!r} is not finite")
    return out


def run_from_args(args: argparse.Namespace) -> int:
    """Run the fake autopilot until ``--duration`` elapses or Ctrl-C; 0 on success."""
    from common.errors import InputError

    validate_args(args)
    try:
        samples = load_samples(args)
    except (TelemetryError, ValueError) as exc:  # ValueError: unknown scenario name
        raise InputError(str(exc)) from None
    rates = dict(FakeAutopilot.DEFAULT_RATES_HZ)
    rates[M.MAVLINK_MSG_ID_ATTITUDE] = args.rate_hz
    fake = FakeAutopilot(
        args.url,
        samples,
        system_id=args.sysid,
        rates_hz=rates,
        gimbal_flags=args.gimbal_flags,
        loop=not args.no_loop,
        serial_urls=list(getattr(args, "serial", None) or []),
        params=parse_params(getattr(args, "param", None) or []),
    )

    def streaming_failed() -> InputError:
        return InputError(f"--url {args.url}: streaming failed: {fake.error}")

    try:
        fake.start()
    except RuntimeError as exc:
        # The thread may fail before start() returns (a send refused at once): same message as later.
        raise (streaming_failed() if fake.error is not None else InputError(str(exc))) from None
    span = samples[-1][0].timestamp - samples[0][0].timestamp
    print(
        f"fake autopilot: system {args.sysid} on {', '.join(fake.urls)}, {len(samples)} samples "
        f"({span:.1f} s), "
        f"ATTITUDE {args.rate_hz:g} Hz",
        flush=True,
    )
    try:
        end = None if args.duration is None else time.monotonic() + args.duration
        # Also leave when the streaming thread died: it used to fail silently and still exit 0.
        while fake.error is None and (end is None or time.monotonic() < end):
            time.sleep(0.05 if end is None else max(0.0, min(0.05, end - time.monotonic())))
    except KeyboardInterrupt:
        pass
    finally:
        fake.stop()
    if fake.error is not None:
        raise streaming_failed()
    print(
        "fake autopilot: sent "
        + ", ".join(f"{fake.sent[(u, 'ATTITUDE')]} ATTITUDE on {u}" for u in fake.urls)
        + f"; received {sum(fake.received.values())} messages",
        flush=True,
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m sim_fixtures.fake_autopilot``."""
    import sys

    from common.errors import EyeInSkyError

    parser = argparse.ArgumentParser(prog="fake_autopilot", description="A fake ArduPilot speaking MAVLink")
    add_arguments(parser)
    try:
        return run_from_args(parser.parse_args(argv))
    except EyeInSkyError as exc:
        print(f"fake_autopilot: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
