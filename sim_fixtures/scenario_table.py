"""The scenario table (``sim_fixtures/scenarios.yaml``): its schema, loading and number expressions.

Each entry is validated into :class:`ScenarioEntry` at load time, so a typo names the scenario and the
key. Numeric fields take a number or a small arithmetic expression over the scenario's own values
(``min_dist_m + 2``, ``0.7 * cam_alt_m``), evaluated by :func:`evaluate` without ``eval``.
"""

from __future__ import annotations

import ast
import math
import operator
import os
from pathlib import Path
from typing import Literal

from pydantic import Field

from common.config_loading import StrictModel, read_yaml, validate
from common.errors import ConfigError

TABLE_PATH = Path(__file__).with_name("scenarios.yaml")
ENV_EXTRA = "EYEINSKY_SCENARIOS"

Number = float | int | str  # a number, or an expression evaluated by ``evaluate``

_BINARY = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv}
_FUNCS = {"min": min, "max": max}


def evaluate(value: Number, names: dict[str, float]) -> float:
    """The value of a number or an expression over ``names`` (+ - * /, unary minus, min, max, pi)."""
    if isinstance(value, int | float):
        return value
    try:
        tree = ast.parse(str(value), mode="eval")
    except SyntaxError:
        raise ValueError(f"not a number or expression: {value!r}") from None
    return _eval(tree.body, names, str(value))


def _eval(node: ast.AST, names: dict[str, float], text: str) -> float:
    if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
        return node.value
    if isinstance(node, ast.Name):
        if node.id == "pi":
            return math.pi
        if node.id not in names:
            raise ValueError(f"{text!r}: unknown name {node.id!r}; known: {', '.join(sorted(names))}, pi")
        return names[node.id]
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        return _BINARY[type(node.op)](_eval(node.left, names, text), _eval(node.right, names, text))
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        return -_eval(node.operand, names, text)
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in _FUNCS:
        return _FUNCS[node.func.id](*(_eval(a, names, text) for a in node.args))
    raise ValueError(f"{text!r}: only numbers, names, + - * /, min() and max() are allowed")


class Row(StrictModel):
    """The thesis-table row a scenario reproduces (X and T scenarios use the same fields)."""

    drones: int = Field(description="number of drones")
    cam_alt_m: int | float = Field(description="camera altitude above the ground, m")
    max_dist_m: int | float = Field(description="largest camera-to-drone distance, m")
    min_dist_m: int | float = Field(description="smallest camera-to-drone distance, m")
    max_alt_diff_m: int | float = Field(description="largest drone height above/below the camera, m")


class PolarPath(StrictModel):
    """A smooth random walk around the camera inside a bearing sector and a range/height band."""

    kind: Literal["polar"] = Field(
        description="path type: 'polar', a random walk in a sector around the camera"
    )
    bearing_half: Number = Field("bearing_half", description="half-width of the bearing sector, rad")
    r_min: Number = Field(description="nearest range, m")
    r_max: Number = Field(description="farthest range, m")
    dh_max: Number = Field("max_alt_diff_m", description="largest height above/below the camera, m")
    leg_s: float = Field(5.0, description="seconds between the walk's random waypoints")
    min_height: float | None = Field(None, description="lowest height relative to the camera, m")


class CrossingPath(StrictModel):
    """A straight pass across the view."""

    kind: Literal["crossing"] = Field(description="path type: 'crossing', a straight pass across the view")
    distance_m: float = Field(description="distance of the pass from the camera, m")
    speed_m_s: float = Field(description="ground speed, m/s")
    height_m: float = Field(description="height above the camera, m")


class CrashPairPath(StrictModel):
    """Two drones converging on a point ahead of the camera, colliding and falling."""

    kind: Literal["crash_pair"] = Field(
        description="path type: 'crash_pair', two drones that collide and fall"
    )
    meet_m: float = Field(description="distance of the meeting point from the camera, m")
    crash_at: float = Field(description="time of the collision, as a share of the duration")


class FollowPath(StrictModel):
    """Ahead of the camera along the camera's own track (the camera follows it)."""

    kind: Literal["follow"] = Field(description="path type: 'follow', ahead of the camera along its track")
    lead_m: Number = Field(description="distance ahead of the camera along its track, m")
    height_m: float = Field(description="height above the track, m")
    wobble: float = Field(description="amplitude of the random sideways/vertical wobble, m")


# A plain union (the strict base's before-validator rules out a discriminator): `kind` picks one.
PathSpec = PolarPath | CrossingPath | CrashPairPath | FollowPath


class TargetGroup(StrictModel):
    """``count`` targets of one class on one kind of path, with ids from ``id`` up."""

    cls: Literal["drone", "bird", "airplane", "helicopter"] = Field(alias="class", description="class")
    id: int = Field(description="track id of the first target")
    count: int = Field(1, ge=1, description="how many targets")
    aim: bool = Field(False, description="the camera pans after / follows these targets")
    variant: int | None = Field(None, description="the class's shape variant (default: random)")
    size_m: float | None = Field(None, description="the target's size (default: random for the class)")
    path: PathSpec = Field(description="how the targets move")


class Occluder(StrictModel):
    """Trees or buildings on the ground around the camera (they hide targets behind them)."""

    kind: Literal["trees", "flanking_trees", "buildings"] = Field(
        description="'trees' around the view, 'flanking_trees' one each side of the view, or 'buildings'"
    )
    count: int = Field(2, description="how many (flanking_trees: always one each side)")
    first_id: int | None = Field(None, description="first occluder id (default: trees 0, buildings 3000)")
    r_min: float = Field(description="nearest distance from the camera, m")
    r_max: float = Field(description="farthest distance from the camera, m")
    spread: float | None = Field(
        None, description="trees only: half-width of the sector around the view (rad); none = all round"
    )
    spread_min: float = Field(0.35, description="flanking_trees: nearest bearing, share of bearing_half")
    spread_max: float = Field(0.8, description="flanking_trees: farthest bearing, share of bearing_half")
    h_min: Number = Field(4.0, description="trees: lowest height, m")
    h_max: Number = Field(18.0, description="tallest tree / building, m")


class Camera(StrictModel):
    """How the camera platform moves."""

    motion: Literal["static", "pan", "follow", "sitl_replay"] = Field(description="kind of motion")
    pan_amplitude: float = Field(0.0, description="pan: swing of the operator's lagging pan, rad")
    jitter_amplitude: float = Field(0.0, description="pan: a faster second swing, rad")
    track: list[list[float]] | None = Field(
        None, description="pan: the camera's own track (m, forward/right/down of its start heading)"
    )
    track_speed: Number = Field(0.0, description="pan: speed along the track, m/s")
    track_t0: float = Field(0.0, description="pan: time at the track's first point, s")
    speed: float = Field(0.0, description="follow: ground speed, m/s")
    sharp_turns: bool = Field(False, description="follow: the track turns sharply instead of wandering")
    yaw_swing: float = Field(0.0, description="follow: amplitude of a yaw swing, rad")
    yaw_swing_period_s: float = Field(1.0, description="follow: period of the yaw swing, s")
    log: str | None = Field(None, description="sitl_replay: the .tlog name in sim_fixtures/sitl_logs")
    log_start_s: float = Field(0.0, description="sitl_replay: log time at the scenario's start, s")
    logged_gimbal_pitch_offset_deg: float | None = Field(
        None, description="sitl_replay: use the log's gimbal, raised by this many degrees"
    )
    bearings: Literal["sweep", "legs"] | None = Field(
        None,
        description="sitl_replay: drones spread over the swept sector (with the logged gimbal: over the "
        "camera's headings, vehicle yaw plus gimbal yaw), or one ahead of each leg",
    )
    bearings_deg: list[float] | None = Field(
        None, description="sitl_replay: the drones' bearings from the starting heading, deg"
    )


class DegradationSpec(StrictModel):
    """Sensor degradations applied to every frame."""

    noise_sigma: float = Field(0.0, description="Gaussian pixel noise, grey levels")
    motion_blur_s: float = Field(0.0, description="exposure time for motion blur, s")


class ScenarioEntry(StrictModel):
    """One simulated scenario."""

    description: str = Field(description="one line shown by `eyeinsky sim list`")
    suite: Literal["accuracy", "replay", "extra"] = Field(
        "extra", description="accuracy: in the accuracy suite; replay: the ego-motion replays"
    )
    thesis: str | None = Field(None, description="the thesis table row it reproduces")
    row: Row = Field(description="drones, camera altitude, distances and altitude difference")
    duration_s: float = Field(gt=0, description="default duration, s")
    camera: Camera = Field(description="how the camera moves")
    degradations: DegradationSpec = Field(default_factory=DegradationSpec, description="sensor degradations")
    targets: list[TargetGroup] = Field(description="the targets, in the order their random draws happen")
    occluders: list[Occluder] = Field(default_factory=list, description="trees and buildings")


def load_table(extra: list[str | Path] | None = None) -> dict[str, ScenarioEntry]:
    """The scenarios of ``scenarios.yaml``, then of ``extra`` files (default: ``$EYEINSKY_SCENARIOS``).

    A later file may add scenarios or replace earlier ones by name. Raises :class:`ConfigError`
    naming the file, the scenario and the key.
    """
    if extra is None:
        extra = [p for p in os.environ.get(ENV_EXTRA, "").split(os.pathsep) if p]
    table: dict[str, ScenarioEntry] = {}
    for path in [TABLE_PATH, *extra]:
        for name, entry in read_yaml(path).items():
            key = str(name).upper()
            if not isinstance(entry, dict):
                raise ConfigError(f"{path}: {name}: a scenario must be a mapping")
            table[key] = validate(entry, ScenarioEntry, f"{path}: {key}")
            _check_expressions(table[key].model_dump(), f"{path}: {key}")
    return table


# The names an expression may use (values here only for the check at load time).
EXPRESSION_NAMES = (*Row.model_fields, "duration_s", "hfov", "bearing_half", "cam_h_half")


def _check_expressions(data: object, origin: str, key: str = "") -> None:
    """Evaluate every expression once, so a typo is a load-time error naming its key."""
    if isinstance(data, dict):
        for k, v in data.items():
            _check_expressions(v, origin, f"{key}.{k}" if key else str(k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            _check_expressions(v, origin, f"{key}.{i}")
    elif isinstance(data, str) and key.rsplit(".", 1)[-1] in _NUMBER_FIELDS:
        try:
            evaluate(data, dict.fromkeys(EXPRESSION_NAMES, 1.0))
        except (ValueError, ZeroDivisionError) as exc:
            raise ConfigError(f"{origin}: {key}: {exc}") from None


_NUMBER_FIELDS = {"bearing_half", "r_min", "r_max", "dh_max", "lead_m", "track_speed", "h_min", "h_max"}
