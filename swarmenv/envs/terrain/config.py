"""Terrain env parameters (docs/self-assembly.md): the s-bot swarm's fields, the arena and the env's own."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from swarmenv.envs.assembly.config import SBotSwarmConfig
from swarmenv.envs.common import check_keys
from swarmenv.sim.support import FootSpec
from swarmenv.sim.terrain import TerrainConfig, scalable_config

__all__ = ["LAYOUTS", "TerrainEnvConfig", "make_config"]

LAYOUTS = ("basic", "scalable")
"""Arena layouts: the 8 m × 2 m arena as configured, or the scalability arena for ``n_robots``."""


@dataclass(frozen=True)
class TerrainEnvConfig(SBotSwarmConfig):
    """Every number of the terrain env; the s-bots' fields are those of the assembly env."""

    n_robots: int = 4
    """s-bots in the arena (the basic experiment's 4)."""
    lifetime: int = 60000
    """Steps per episode (truncation): 6000 s at 0.1 s a step, the basic experiment's runs."""
    terrain: TerrainConfig = dataclasses.field(default_factory=TerrainConfig)
    """The arena: dimensions, holes, pipes, bar codes, reflective floor, light and objects."""
    foot: FootSpec = dataclasses.field(default_factory=FootSpec)
    """How s-bots stand on the ground: who is supported and who falls."""
    start_margin: float = 0.06
    """Robots start with their centres at least radius + this (m) inside the start zone."""
    start_gap: float = 0.04
    """Robots start at least this far apart, rim to rim (m)."""
    heading_noise: float = 0.2
    """Std of the start headings around the light's direction (radians)."""
    object_range: float = 0.15
    """An object is detected ahead when its rim is within this distance (m) of the robot's rim."""
    object_cone: float = math.radians(30.0)
    """...and the bearing of its centre within this angle (radians) of the robot's front."""
    object_reflectivity: float = 1.0
    """The proximity sensors read an object at gap d as a robot at gap d / this (> 1: reflective)."""
    push_distance: float = 0.3
    """An object counts as pushed once its centre has moved this far (m) toward the light (+x)."""
    push_reward: float = 1.0
    """Reward to each standing robot for each object pushed, at the step it counts."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.terrain, TerrainConfig):
            raise TypeError(f"terrain must be a TerrainConfig, got {type(self.terrain).__name__}")
        if not isinstance(self.foot, FootSpec):
            raise TypeError(f"foot must be a FootSpec, got {type(self.foot).__name__}")
        for name in ("object_range", "object_cone", "object_reflectivity", "push_distance"):
            self._positive(name)
        for name in ("start_margin", "start_gap", "heading_noise", "push_reward"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"config field {name!r} must be a non-negative number, got {value!r}")
        if self.object_cone > math.pi:
            raise ValueError(f"object_cone must be at most π (all round), got {self.object_cone!r}")

    @property
    def obs_size(self) -> int:
        """The assembly observation, then object ahead 1 and fallen 1."""
        return super().obs_size + 2


def _nested(cls: type, kind: str, value: Any) -> Any:
    """A nested config given as a dict of its fields becomes the dataclass (strict keys)."""
    if isinstance(value, dict):
        check_keys(cls, kind, value)
        return cls(**value)
    return value


def make_config(layout: str = "basic", **overrides: Any) -> TerrainEnvConfig:
    """A config with fields replaced (``terrain`` and ``foot`` may be dicts of their fields);
    unknown keys are errors listing the valid ones. The ``scalable`` layout sets the arena's
    width, bridges and objects from ``n_robots`` (``scalable_config``), the rest as given."""
    if layout not in LAYOUTS:
        raise ValueError(f"unknown terrain layout {layout!r}; valid: {', '.join(LAYOUTS)}")
    check_keys(TerrainEnvConfig, "terrain env", overrides)
    fields = dict(overrides)
    fields["terrain"] = _nested(TerrainConfig, "terrain", fields.get("terrain", TerrainConfig()))
    if "foot" in fields:
        fields["foot"] = _nested(FootSpec, "foot", fields["foot"])
    if layout == "scalable":
        fields["terrain"] = scalable_config(fields.get("n_robots", TerrainEnvConfig.n_robots),
                                            fields["terrain"])
    return TerrainEnvConfig(**fields)
