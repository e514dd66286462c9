"""Re-exports :mod:`common.config_loading` (the strict config model lives in the bottom layer)."""

from common.config_loading import (
    StrictModel,
    deep_merge,
    format_validation_error,
    load_yaml_model,
    read_yaml,
    validate,
)

__all__ = ["StrictModel", "deep_merge", "format_validation_error", "load_yaml_model", "read_yaml", "validate"]
