"""Re-exports :mod:`common.errors` (the error types live in the bottom layer, usable by every package)."""

from common.errors import ConfigError, EyeInSkyError, InputError

__all__ = ["ConfigError", "EyeInSkyError", "InputError"]
