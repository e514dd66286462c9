"""Telemetry files beside a recorded video: attitude (+ gimbal) and position samples, by time.

Two formats: ``telemetry.csv`` (docs/INTERFACES.md) with columns ``t,roll,pitch,yaw,rollspeed,
pitchspeed,yawspeed,gq_w,gq_x,gq_y,gq_z,lat,lon,alt,vn,ve,vd``, ``t`` in seconds from the start of the
video, angles in radians, the gimbal quaternion relative to the body (empty when there is no gimbal);
or the flight's MAVLink ``.tlog`` (ATTITUDE, GIMBAL_DEVICE_ATTITUDE_STATUS, GLOBAL_POSITION_INT), its
time counted from its first ATTITUDE. ``source.telemetry_offset_s`` is the telemetry time at the
video's first frame, for a log that started before the recording.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

from common.errors import InputError
from perception.types import Attitude, VehiclePosition

REQUIRED = ("t", "roll", "pitch", "yaw")
_NUMERIC = ("roll", "pitch", "yaw", "rollspeed", "pitchspeed", "yawspeed", "gq_w", "gq_x", "gq_y", "gq_z",
            "lat", "lon", "alt", "vn", "ve", "vd")  # fmt: skip


def _f(row: dict[str, str], key: str, default: float = 0.0) -> float:
    v = (row.get(key) or "").strip()
    return float(v) if v else default


def read_telemetry_csv(path: str | Path) -> tuple[list[Attitude], list[VehiclePosition], list[str]]:
    """Parse the file into time-sorted attitudes and positions.

    Rows that do not parse are skipped and reported in the returned warnings (one line, counted);
    a missing file or missing columns raise :class:`InputError` naming the file.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: telemetry file not found")
    try:
        return _parse_csv(p)
    except UnicodeDecodeError:
        raise InputError(
            f"{p}: not a telemetry CSV (binary, not UTF-8 text); give a telemetry.csv "
            "(docs/INTERFACES.md) or the flight's MAVLink log with a .tlog suffix"
        ) from None
    except csv.Error as exc:
        raise InputError(f"{p}: not a telemetry CSV ({exc})") from None
    except OSError as exc:
        raise InputError(f"{p}: cannot read the telemetry ({exc.strerror or exc})") from None


def _parse_csv(p: Path) -> tuple[list[Attitude], list[VehiclePosition], list[str]]:
    atts: list[Attitude] = []
    poss: list[VehiclePosition] = []
    bad: list[int] = []
    non_finite: list[int] = []  # NaN/inf in a row: skipped (interpolation would spread it)
    out_of_order: list[int] = []  # t not after the previous row's: kept, sorted below
    last_t = -math.inf
    with p.open(newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in REQUIRED if c not in (reader.fieldnames or [])]
        if missing:
            raise InputError(f"{p}: telemetry CSV lacks column(s) {', '.join(missing)}")
        for lineno, row in enumerate(reader, start=2):
            try:
                t = _f(row, "t", math.nan)
                if not all(math.isfinite(_f(row, k)) for k in _NUMERIC) or not math.isfinite(t):
                    non_finite.append(lineno)
                    continue
                if t <= last_t:
                    out_of_order.append(lineno)
                last_t = max(last_t, t)
                q = None
                if (row.get("gq_w") or "").strip():
                    q = (_f(row, "gq_w"), _f(row, "gq_x"), _f(row, "gq_y"), _f(row, "gq_z"))
                atts.append(
                    Attitude(
                        t,
                        _f(row, "roll"),
                        _f(row, "pitch"),
                        _f(row, "yaw"),
                        _f(row, "rollspeed"),
                        _f(row, "pitchspeed"),
                        _f(row, "yawspeed"),
                        gimbal_q=q,
                        gimbal_frame="body",
                    )
                )
                if (row.get("lat") or "").strip():
                    poss.append(
                        VehiclePosition(
                            t,
                            _f(row, "lat"),
                            _f(row, "lon"),
                            _f(row, "alt"),
                            vn=_f(row, "vn"),
                            ve=_f(row, "ve"),
                            vd=_f(row, "vd"),
                        )
                    )
            except ValueError:
                bad.append(lineno)
    warnings = []
    if bad:
        warnings.append(f"{p}: skipped {len(bad)} unparseable telemetry row(s), first at line {bad[0]}")
    if non_finite:
        warnings.append(
            f"{p}: skipped {len(non_finite)} telemetry row(s) with NaN/inf values, "
            f"first at line {non_finite[0]}"
        )
    if out_of_order:
        warnings.append(
            f"{p}: {len(out_of_order)} telemetry row(s) out of time order or repeated (first at line "
            f"{out_of_order[0]}); sorted by t"
        )
    atts.sort(key=lambda a: a.timestamp if math.isfinite(a.timestamp) else math.inf)
    poss.sort(key=lambda a: a.timestamp if math.isfinite(a.timestamp) else math.inf)
    return atts, poss, warnings


def read_telemetry_tlog(path: str | Path) -> tuple[list[Attitude], list[VehiclePosition], list[str]]:
    """Attitudes (with the latest gimbal quaternion) and positions of a MAVLink ``.tlog``, t from 0.

    Raises:
        InputError: the file is missing or holds no ATTITUDE of the vehicle (system 1, component 1).
    """
    from mavlink_bridge.tlog import TlogError, read_tlog

    try:
        samples = read_tlog(path)
    except TlogError as exc:
        raise InputError(str(exc)) from None
    except (OSError, ValueError) as exc:  # pymavlink's own parse errors
        raise InputError(f"{path}: not a readable MAVLink log ({type(exc).__name__}: {exc})") from None
    atts = [a for a, _ in samples]
    poss = [q for _, q in samples if q is not None]
    return atts, poss, []


def read_telemetry(
    path: str | Path, offset_s: float = 0.0
) -> tuple[list[Attitude], list[VehiclePosition], list[str]]:
    """A telemetry CSV or (by its ``.tlog`` suffix) a MAVLink log, on the video's clock.

    Args:
        path: the file.
        offset_s: telemetry time at the video's first frame; every sample moves ``offset_s`` earlier.
    """
    p = Path(path)
    atts, poss, warns = read_telemetry_tlog(p) if p.suffix.lower() == ".tlog" else read_telemetry_csv(p)
    if offset_s:
        atts = [dataclasses.replace(a, timestamp=a.timestamp - offset_s) for a in atts]
        poss = [dataclasses.replace(q, timestamp=q.timestamp - offset_s) for q in poss]
    return atts, poss, warns
