"""``ScenarioSpec``: what a simulated scenario is made of, as the suite's builder returns it."""

from __future__ import annotations

from dataclasses import dataclass, field

from sim_fixtures.pose import PlatformMotion
from sim_fixtures.render import Scene
from sim_fixtures.sensor import Degradations


@dataclass
class ScenarioSpec:
    """What a scenario is made of (built by ``sim_fixtures.suite``)."""

    name: str
    description: str
    duration_s: float
    platform: PlatformMotion
    scene: Scene
    degradations: Degradations = field(default_factory=Degradations)
    fps: float = 30.0
    meta: dict = field(default_factory=dict)
