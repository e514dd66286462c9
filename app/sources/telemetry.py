"""``telemetry.csv`` beside a recorded video: attitude (+ gimbal) and position, replayed by frame time.

Columns (docs/INTERFACES.md): ``t,roll,pitch,yaw,rollspeed,pitchspeed,yawspeed,gq_w,gq_x,gq_y,gq_z,
lat,lon,alt,vn,ve,vd``; ``t`` in seconds from the start of the video, angles in radians, the
gimbal quaternion relative to the body (empty when there is no gimbal).
"""

from __future__ import annotations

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
    """Feeds a recorded telemetry stream into attitude/position buffers as the video's clock advances.

    Samples are pushed lazily up to ``t + lookahead_s`` (interpolation needs the sample after the
    frame), so bounded buffers work just as they do with a live MAVLink feed.
    """

    def __init__(
        self,
        attitudes: list[Attitude],
        positions: list[VehiclePosition],
        buffer,
        positions_buffer=None,
        lookahead_s: float = 0.5,
        max_age_s: float = 0.2,
    ) -> None:
        from app.runtime.position import PositionBuffer

        self._atts = attitudes
        self._pos = positions
        self._buffer = buffer
        self._pos_buffer = positions_buffer if positions_buffer is not None else PositionBuffer()
        self._next_att = 0
        self._next_pos = 0
        self._lookahead = lookahead_s
        self._max_age = max_age_s

    def at(self, t: float) -> tuple[Attitude | None, VehiclePosition | None]:
        """Attitude interpolated at ``t`` and the latest position at or before ``t`` (None when stale)."""
        horizon = t + self._lookahead
        while self._next_att < len(self._atts) and self._atts[self._next_att].timestamp <= horizon:
            self._buffer.push(self._atts[self._next_att])
            self._next_att += 1
        while self._next_pos < len(self._pos) and self._pos[self._next_pos].timestamp <= horizon:
            self._pos_buffer.push(self._pos[self._next_pos])
            self._next_pos += 1
        return self._buffer.at(t, max_age_s=self._max_age), self._pos_buffer.at(t)
