"""argparse ``type=`` callables that refuse non-finite and out-of-range numbers.

``type=float`` takes "nan" and "inf", and a comparison with NaN is always False, so a range check
written after parsing lets NaN through; these check at parse time and argparse names the flag.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


def number(
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    integer: bool = False,
) -> Callable[[str], float | int]:
    """A parser for a finite number in [lo, hi] ((lo, hi] with ``lo_open``), optionally an integer."""

    def parse(text: str) -> float | int:
        try:
            value: float | int = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"not {'an integer' if integer else 'a number'}: {text!r}"
            ) from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
        if lo is not None and (value <= lo if lo_open else value < lo):
            raise argparse.ArgumentTypeError(f"must be {'>' if lo_open else '>='} {lo:g}, got {text!r}")
        if hi is not None and value > hi:
            raise argparse.ArgumentTypeError(f"must be <= {hi:g}, got {text!r}")
        return value

    parse.__name__ = "integer" if integer else "number"  # argparse shows it in "invalid ... value"
    return parse


def seed_list(text: str) -> list[int]:
    """``"1001-1005"`` or ``"1,2,5"`` (or both, comma-separated) as a list of seeds."""
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.strip().partition("-")
        try:
            out += list(range(int(lo), int(hi or lo) + 1))
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a seed or a range of seeds: {part!r}") from None
    return out
