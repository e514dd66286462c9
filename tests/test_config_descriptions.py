"""Every configuration field says what it is: the house rule "every field has a description".

The walk starts at ``AppConfig`` (what ``eyeinsky run`` validates) and at the scenario table's
``ScenarioEntry`` (what ``sim_fixtures/scenarios.yaml`` validates), and follows every field whose type
holds a model: nested sections, ``list[...]``/``dict[..., ...]`` of models, optionals and unions (the
scenario paths), so a section added anywhere in the tree is checked without listing it here.
"""

from __future__ import annotations

import types
import typing

from pydantic import BaseModel

from app.config import AppConfig
from sim_fixtures.scenario_table import ScenarioEntry


def _models_in(annotation: object) -> list[type[BaseModel]]:
    """The pydantic models a field's type can hold (through Optional, unions, lists, dicts, Annotated)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    origin = typing.get_origin(annotation)
    if origin is typing.Literal:
        return []
    args = typing.get_args(annotation)
    if origin is typing.Annotated:
        args = args[:1]
    elif origin is None and not isinstance(annotation, types.UnionType):
        return []
    return [m for a in args for m in _models_in(a)]


def _walk(root: type[BaseModel], path: str) -> dict[type[BaseModel], str]:
    """Every model reachable from ``root``, with the dotted key where it is first met."""
    found: dict[type[BaseModel], str] = {}
    todo = [(root, path)]
    while todo:
        model, where = todo.pop()
        if model in found:
            continue
        found[model] = where
        for name, info in model.model_fields.items():
            key = info.alias or name
            for sub in _models_in(info.annotation):
                todo.append((sub, f"{where}.{key}" if where else key))
    return found


def _undescribed() -> dict[str, str]:
    """``Model.field`` -> dotted config key, for every field without a non-empty description."""
    missing: dict[str, str] = {}
    for root, path in ((AppConfig, ""), (ScenarioEntry, "scenarios.yaml <name>")):
        for model, where in _walk(root, path).items():
            for name, info in model.model_fields.items():
                if not (info.description or "").strip():
                    key = info.alias or name
                    missing[f"{model.__name__}.{name}"] = f"{where}.{key}" if where else key
    return missing


def test_the_walk_reaches_nested_sections_collections_and_unions():
    # Guards the guard: a walk that stopped at the top level would pass with nothing checked.
    from perception.geometry.config import SizePrior
    from perception.tracking.config import KalmanConfig, ReentryConfig
    from sim_fixtures.scenario_table import CrashPairPath, FollowPath, Occluder, PolarPath, TargetGroup

    app = _walk(AppConfig, "")
    assert app[KalmanConfig] == "tracker.kalman"
    assert app[ReentryConfig] == "tracker.reentry"
    assert app[SizePrior] == "geometry.size_priors"  # dict[str, SizePrior]
    sim = _walk(ScenarioEntry, "scenario")
    assert sim[TargetGroup] == "scenario.targets"  # list[TargetGroup]
    assert sim[Occluder] == "scenario.occluders"
    for path in (PolarPath, CrashPairPath, FollowPath):  # members of the PathSpec union
        assert sim[path] == "scenario.targets.path"
    assert len(app) >= 20


def test_every_config_field_has_a_description():
    missing = _undescribed()
    new = sorted(f"{k} ({missing[k]})" for k in missing)
    assert not new, "config fields without Field(description=...): " + ", ".join(new)
