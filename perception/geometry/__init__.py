"""Geometry stage: rotation conventions and per-target bearing / range / geolocation."""

from perception.geometry.config import GeometryConfig, SizePrior
from perception.geometry.target import TargetGeometry

__all__ = ["GeometryConfig", "SizePrior", "TargetGeometry"]
