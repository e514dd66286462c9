"""``--print-config --explain``: the resolved configuration as YAML with each key's description.

The output is the same YAML as plain ``--print-config`` (it loads back to the same values), with every
field's ``Field(description=...)`` as a comment at the end of its line.
"""

from __future__ import annotations

from typing import Any

import yaml
from pydantic import BaseModel

from common.redaction import redact

_INDENT = "  "


def _flow(value: Any) -> str:
    """One value as single-line YAML (flow style for lists and mappings)."""
    text = yaml.safe_dump(value, default_flow_style=True, width=1 << 30, allow_unicode=True)
    return text.removesuffix("\n").removesuffix("\n...").strip()


def _comment(description: str | None) -> str:
    return f"  # {' '.join(description.split())}" if description and description.strip() else ""


def _lines(model: BaseModel, data: dict[str, Any], depth: int) -> list[str]:
    out: list[str] = []
    pad = _INDENT * depth
    for name, info in type(model).model_fields.items():
        value, shown = getattr(model, name), data[name]
        note = _comment(info.description)
        if isinstance(value, BaseModel):
            out.append(f"{pad}{name}:{note}")
            out.extend(_lines(value, shown, depth + 1))
        elif isinstance(value, dict) and value and all(isinstance(v, BaseModel) for v in value.values()):
            out.append(f"{pad}{name}:{note}")
            for key, sub in value.items():
                out.append(f"{pad}{_INDENT}{_flow(key)}:")
                out.extend(_lines(sub, shown[key], depth + 2))
        else:
            out.append(f"{pad}{name}: {_flow(shown)}{note}")
    return out


def explain_yaml(cfg: BaseModel) -> str:
    """``cfg`` as YAML (secrets masked), each field followed by its description as a comment."""
    return "\n".join(_lines(cfg, redact(cfg.model_dump(mode="json")), 0)) + "\n"
