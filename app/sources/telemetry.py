"""Replays recorded telemetry beside a video into the runtime's attitude/position buffers.

The file readers (``telemetry.csv`` and ``.tlog``) live in :mod:`mavlink_bridge.telemetry_files`, where
the fake autopilot reads them too; they are re-exported here.
"""

from __future__ import annotations

from mavlink_bridge.telemetry_files import (
    read_telemetry,
    read_telemetry_csv,
    read_telemetry_tlog,
)
from perception.types import Attitude, VehiclePosition

__all__ = ["TelemetryReplay", "read_telemetry", "read_telemetry_csv", "read_telemetry_tlog"]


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
        from app.sources.position import PositionBuffer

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
