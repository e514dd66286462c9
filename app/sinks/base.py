"""The sink interface every output implements."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

from perception.types import CameraIntrinsics, FrameResult, Modality


@dataclass
class RunContext:
    """What a sink may need to know about the run before the first frame."""

    out_dir: Path | None
    modality: Modality
    intrinsics: CameraIntrinsics | None
    fps: float
    simulated: bool = False
    source: str = ""
    vehicle: str = "uav1"
    config: dict[str, Any] = field(default_factory=dict)  # the resolved config, JSON-able
    model_versions: dict[str, str] = field(default_factory=dict)


@runtime_checkable
class Sink(Protocol):
    """A consumer of per-frame results. ``write`` must be quick; slow sinks are wrapped async."""

    name: str

    def open(self, ctx: RunContext) -> None:
        """Prepare outputs (files, sockets) before the first frame."""

    def write(self, result: FrameResult) -> None:
        """Consume one frame's result."""

    def close(self) -> None:
        """Flush and finalise outputs; files must be complete and valid afterwards."""
