"""Re-exports :mod:`app.sources.position` (the telemetry replay fills the buffer, so it sits there)."""

from app.sources.position import PositionBuffer

__all__ = ["PositionBuffer"]
