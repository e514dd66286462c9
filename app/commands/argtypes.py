"""Re-exports :mod:`common.argtypes` (the argparse number parsers, shared with ``bench/``)."""

from common.argtypes import number

__all__ = ["number"]
