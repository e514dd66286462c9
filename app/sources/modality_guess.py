"""The camera's modality from its first frames, for sources configured ``modality: auto``.

A thermal camera's video is grey: a single channel, or three equal channels once decoded. An
encoder's colour conversion may leave a grey clip with a small constant tint (OpenCV's MPEG-4
writer adds about 3 levels), but never with colour that varies across the picture, while a colour
camera shows both, even against an overcast sky. A blank frame (a camera still starting, a
thermal camera's shutter closed for its flat-field correction) says nothing, so the guess looks
past such frames, up to ``LOOK_AHEAD`` of them. A monochrome visible camera looks the same as a
thermal one, and a thermal camera that encodes a false-colour palette does not, so the guess is
printed at start-up and ``--modality`` overrides it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from perception.types import Modality

RequestedModality = Literal["auto", "rgb", "ir"]

# A frame is grey when the colour differences B-G and R-G vary by less than this across the
# picture (standard deviation, levels of 255) and their means stay under GREY_MAX_TINT.
GREY_MAX_SPREAD = 0.5
GREY_MAX_TINT = 4.0
# A frame whose brightness varies by less than this (standard deviation, levels) is blank.
BLANK_MAX_LUMA_STD = 1.0
LOOK_AHEAD = 60  # frames: two seconds at 30 fps


@dataclass(frozen=True)
class Chroma:
    """How much colour a frame holds: its constant tint and the colour's variation across it."""

    tint: float  # largest |mean| of B-G and R-G, levels
    spread: float  # largest standard deviation of B-G and R-G, levels
    luma_std: float = 255.0  # standard deviation of the brightness, levels

    @property
    def grey(self) -> bool:
        """True for a frame a thermal (or monochrome) camera would give."""
        return self.spread < GREY_MAX_SPREAD and self.tint < GREY_MAX_TINT

    @property
    def blank(self) -> bool:
        """True for a uniform frame, which tells nothing about the camera."""
        return self.luma_std < BLANK_MAX_LUMA_STD


def chroma_of(frame: np.ndarray) -> Chroma:
    """The colour statistics of a BGR (or single-channel) frame."""
    if frame.ndim == 2 or frame.shape[2] == 1:
        return Chroma(0.0, 0.0, float(frame[::2, ::2].astype(np.float32).std()))
    f = frame[::2, ::2, :3].astype(np.float32)  # every other pixel is plenty, and 4x cheaper
    bg, rg = f[..., 0] - f[..., 1], f[..., 2] - f[..., 1]
    return Chroma(
        tint=float(max(abs(bg.mean()), abs(rg.mean()))),
        spread=float(max(bg.std(), rg.std())),
        luma_std=float(f.mean(axis=2).std()),
    )


def read_ahead(
    first: Any, read: Callable[[], tuple[bool, Any]], keep: Callable[[Any], None]
) -> Iterator[Any]:
    """The frames for :func:`resolve_modality`: ``first``, then what ``read`` (a capture's) gives,
    only as far as the guess asks; each read frame goes to ``keep`` so that the source still
    delivers it."""
    yield first
    while True:
        ok, img = read()
        if not ok or img is None:
            return
        keep(img)
        yield img


def resolve_modality(requested: RequestedModality, frames: Iterable[np.ndarray]) -> tuple[Modality, str]:
    """The modality to run with, and why: ``requested`` itself unless it is ``auto``.

    ``frames`` are the source's first frames, read lazily: only as many as it takes to get past
    blank ones. When all ``LOOK_AHEAD`` are blank, ``rgb`` is assumed and the reason says so.
    """
    if requested != "auto":
        return requested, "set in the configuration"
    c = None
    for i, frame in enumerate(frames):
        c = chroma_of(frame)
        if not c.blank or i + 1 >= LOOK_AHEAD:
            break
    if c is None or c.blank:
        return "rgb", "auto: the first frames are blank, rgb assumed; --modality ir for a thermal camera"
    if c.grey:
        return "ir", (
            f"auto: the picture is grey (colour spread {c.spread:.2f}, tint {c.tint:.1f}), as a "
            "thermal camera's; --modality rgb for a monochrome visible camera"
        )
    return "rgb", (
        f"auto: the picture is in colour (colour spread {c.spread:.1f}, tint {c.tint:.1f}); "
        "--modality ir for a thermal camera with a colour palette"
    )
