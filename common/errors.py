"""User-facing errors: caught by the CLI and printed as one line, never a deep stack trace."""


class EyeInSkyError(Exception):
    """Base class for errors the CLI reports as a single clear line."""


class ConfigError(EyeInSkyError):
    """A configuration value is invalid; the message names the file and the key."""


class InputError(EyeInSkyError):
    """An input file (video, ground truth, telemetry, model) is missing or malformed."""
