"""The camera's modality from its first frame, for sources configured ``modality: auto``.

A thermal camera's video is grey: a single channel, or three equal channels once decoded. An
encoder's colour conversion may leave a grey clip with a small constant tint (OpenCV's MPEG-4
writer adds about 3 levels), but never with colour that varies across the picture, while a colour
camera shows both, even against an overcast sky. A monochrome visible camera looks the same as a
thermal one, and a thermal camera that encodes a false-colour palette does not, so the guess is
printed at start-up and ``--modality`` overrides it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from perception.types import Modality

RequestedModality = Literal["auto", "rgb", "ir"]

# A frame is grey when the colour differences B-G and R-G vary by less than this across the
# picture (standard deviation, levels of 255) and their means stay under GREY_MAX_TINT.
GREY_MAX_SPREAD = 0.5
GREY_MAX_TINT = 4.0


@dataclass(frozen=True)
class Chroma:
    """How much colour a frame holds: its constant tint and the colour's variation across it."""

    tint: float  # largest |mean| of B-G and R-G, levels
    spread: float  # largest standard deviation of B-G and R-G, levels

    @property
    def grey(self) -> bool:
        """True for a frame a thermal (or monochrome) camera would give."""
        return self.spread < GREY_MAX_SPREAD and self.tint < GREY_MAX_TINT


def chroma_of(frame: np.ndarray) -> Chroma:
    """The colour statistics of a BGR (or single-channel) frame."""
    if frame.ndim == 2 or frame.shape[2] == 1:
        return Chroma(0.0, 0.0)
    f = frame[::2, ::2, :3].astype(np.float32)  # every other pixel is plenty, and 4x cheaper
    bg, rg = f[..., 0] - f[..., 1], f[..., 2] - f[..., 1]
    return Chroma(tint=float(max(abs(bg.mean()), abs(rg.mean()))), spread=float(max(bg.std(), rg.std())))


def resolve_modality(requested: RequestedModality, frame: np.ndarray) -> tuple[Modality, str]:
    """The modality to run with, and why: ``requested`` itself unless it is ``auto``."""
    if requested != "auto":
        return requested, "set in the configuration"
    c = chroma_of(frame)
    if c.grey:
        return "ir", (
            f"auto: the first frame is grey (colour spread {c.spread:.2f}, tint {c.tint:.1f}), as a "
            "thermal camera's; --modality rgb for a monochrome visible camera"
        )
    return "rgb", (
        f"auto: the first frame is in colour (colour spread {c.spread:.1f}, tint {c.tint:.1f}); "
        "--modality ir for a thermal camera with a colour palette"
    )
