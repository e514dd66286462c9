"""Re-exports :mod:`common.argtypes` (the argparse number and seed parsers, shared with ``bench/``)."""

from common.argtypes import number, seed_list

__all__ = ["number", "seed_list"]
