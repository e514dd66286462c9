"""``telemetry.csv`` beside a recorded video: attitude (+ gimbal) and position, replayed by frame time.

Columns (docs/INTERFACES.md): ``t,roll,pitch,yaw,rollspeed,pitchspeed,yawspeed,gq_w,gq_x,gq_y,gq_z,
lat,lon,alt,vn,ve,vd``; ``t`` in seconds from the start of the video, angles in radians, the
gimbal quaternion relative to the body (empty when there is no gimbal).
"""

from __future__ import annotations

import bisect
import csv
import math
from pathlib import Path

from app.errors import InputError
from perception.types import Attitude, VehiclePosition

REQUIRED = ("t", "roll", "pitch", "yaw")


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
    atts: list[Attitude] = []
    poss: list[VehiclePosition] = []
    bad: list[int] = []
    with p.open(newline="") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in REQUIRED if c not in (reader.fieldnames or [])]
        if missing:
            raise InputError(f"{p}: telemetry CSV lacks column(s) {', '.join(missing)}")
        for lineno, row in enumerate(reader, start=2):
            try:
                t = _f(row, "t", math.nan)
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
    atts.sort(key=lambda a: a.timestamp if math.isfinite(a.timestamp) else math.inf)
    poss.sort(key=lambda a: a.timestamp if math.isfinite(a.timestamp) else math.inf)
    return atts, poss, warnings


class TelemetryReplay:
    """Feeds a recorded telemetry stream into an attitude buffer as the video's clock advances.

    Samples are pushed lazily up to ``t + lookahead_s`` (interpolation needs the sample after the
    frame), so a bounded buffer works just as it does with a live MAVLink feed.
    """

    def __init__(
        self,
        attitudes: list[Attitude],
        positions: list[VehiclePosition],
        buffer,
        lookahead_s: float = 0.5,
        max_age_s: float = 0.2,
    ) -> None:
        self._atts = attitudes
        self._pos = positions
        self._pos_t = [p.timestamp for p in positions]
        self._buffer = buffer
        self._next = 0
        self._lookahead = lookahead_s
        self._max_age = max_age_s

    def at(self, t: float) -> tuple[Attitude | None, VehiclePosition | None]:
        """Attitude interpolated at ``t`` (via the buffer) and the latest position at or before ``t``."""
        while self._next < len(self._atts) and self._atts[self._next].timestamp <= t + self._lookahead:
            self._buffer.push(self._atts[self._next])
            self._next += 1
        att = self._buffer.at(t, max_age_s=self._max_age)
        pos = None
        i = bisect.bisect_right(self._pos_t, t) - 1
        if i >= 0 and t - self._pos_t[i] <= max(self._max_age, 1.0):
            pos = self._pos[i]
        return att, pos
