"""Load YAML into pydantic models with errors that name the file and the offending key."""

from __future__ import annotations

import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError, ValidationInfo, field_validator

from common.errors import ConfigError
from common.redaction import MASK, is_secret_key

M = TypeVar("M", bound=BaseModel)


class StrictModel(BaseModel):
    """Base for every config section: unknown keys are errors (a typo must not pass silently)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    @field_validator("*", mode="before")
    @classmethod
    def _no_bool_for_number(cls, value: Any, info: ValidationInfo) -> Any:
        # YAML's ``true`` is a bool and bool subclasses int, so pydantic would read ``max_frames: true``
        # as 1: a typo that runs silently on a wrong value.
        if isinstance(value, bool) and info.field_name is not None:
            field = cls.model_fields.get(info.field_name)
            if field is not None and _numeric_not_bool(field.annotation):
                raise ValueError(f"need a number, not {str(value).lower()}")
        return value


def _numeric_not_bool(annotation: Any) -> bool:
    """Whether a field's type takes numbers (int/float, possibly optional) and not booleans."""
    union = typing.get_origin(annotation) in (typing.Union, types.UnionType)
    args = typing.get_args(annotation) if union else ()
    kinds = set(args) if args else {annotation}
    return bool(kinds & {int, float}) and bool not in kinds


def format_validation_error(exc: ValidationError, origin: str) -> str:
    """One line per problem: ``origin: a.b.c: message (got value)``."""
    lines = []
    for err in exc.errors():
        key = ".".join(str(p) for p in err["loc"]) or "<root>"
        got = err.get("input")
        if err["loc"] and is_secret_key(str(err["loc"][-1])):
            got = MASK  # a rejected secret is still a secret
        shown = "" if isinstance(got, dict) else f" (got {got!r})"
        lines.append(f"{origin}: {key}: {err['msg']}{shown}")
    return "; ".join(lines)


def validate(data: dict[str, Any], model: type[M], origin: str = "<config>") -> M:
    """Validate a mapping into ``model``; raise :class:`ConfigError` naming the key on failure."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, origin)) from None


def read_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping; missing files and syntax errors become :class:`ConfigError`."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: config file not found")
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a YAML config (not UTF-8 text)") from None
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read the config ({exc.strerror or exc})") from None
    try:
        data = yaml.safe_load(text) or {}
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: invalid YAML: {exc}".replace("\n", " ")) from None
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: top level must be a mapping, got {type(data).__name__}")
    return data


def deep_merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """Recursively merge ``override`` into a copy of ``base`` (override wins)."""
    out = dict(base)
    for k, v in override.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = v
    return out


def load_yaml_model(path: str | Path, model: type[M]) -> M:
    """Read ``path`` and validate it into ``model``."""
    return validate(read_yaml(path), model, str(path))
