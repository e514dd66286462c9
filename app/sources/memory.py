"""Frames already in memory (pre-rendered benchmark input, tests) behind the source interface."""

from __future__ import annotations

from collections.abc import Iterator, Sequence

from app.sources.base import SourceInfo, SourceItem


class MemorySource:
    """Yields the given items in order; ``info`` describes them (offline unless told otherwise)."""

    def __init__(self, items: Sequence[SourceItem], info: SourceInfo) -> None:
        self._items = list(items)
        self.info = info
        self.warnings: list[str] = []

    def __iter__(self) -> Iterator[SourceItem]:
        return iter(self._items)

    def close(self) -> None:
        """Nothing to release."""


def prerender_sim(
    scenario: str,
    modality: str = "rgb",
    *,
    image: str | None = None,
    width: int = 360,
    height: int = 360,
    frames: int | None = None,
    duration_s: float | None = None,
    seed: int = 0,
) -> MemorySource:
    """Render a scenario up front so that timing the pipeline leaves the renderer out."""
    from app.sources.sim_source import SimSource

    src = SimSource(
        scenario,
        modality,
        seed=seed,
        width=width,
        height=height,
        duration_s=duration_s,
        ir_image=image or "thermal",
    )
    items = []
    for item in src:
        items.append(item)
        if frames is not None and len(items) >= frames:
            break
    info = src.info
    info.num_frames = len(items)
    return MemorySource(items, info)
