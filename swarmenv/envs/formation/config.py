"""Formation-control task parameters (docs/formations.md): one frozen dataclass."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from swarmenv.envs.common import check_keys

__all__ = ["FORMATIONS", "FormationConfig", "make_config"]

FORMATIONS = ("triangle", "square", "line", "column", "wedge", "diamond")
"""Target formations: physicomimetic lattices and chain formations."""


@dataclass(frozen=True)
class FormationConfig:
    """Every number of the formation env."""

    n_robots: int = 7
    """Robots in the swarm."""
    formation: str = "triangle"
    """Target formation the metrics measure: one of FORMATIONS."""
    spacing: float = 1.0
    """Desired neighbour distance R in metres."""
    sensing_radius: float | None = None
    """Range of neighbour sensing; None means 1.5·R."""
    max_neighbours: int = 8
    """Neighbours reported per robot (the closest first)."""
    range_noise: float = 0.0
    """Std of sensed ranges, as a fraction of the range."""
    bearing_noise: float = 0.0
    """Std of sensed bearings in radians."""
    robot_radius: float = 0.1
    """Robot disc radius in metres."""
    robot_mass: float = 0.2
    """Robot mass in kilograms."""
    robot_force: float = 2.0
    """Largest force of the holonomic drive (N)."""
    v_max: float = 0.3
    """Largest speed in m/s (actions are fractions of it)."""
    dt: float = 0.1
    """Seconds per step."""
    lifetime: int = 2000
    """Steps per episode (truncation)."""
    start_density: float = 1.2
    """Start area per robot in R²: robots start uniformly in a square of n·density·R²."""
    connected_start: bool = True
    """Redraw random starts until the sensing graph is connected."""
    walls: bool = False
    """Wall in the arena (otherwise an open plane)."""
    arena: float | None = None
    """Side of the arena (walls, rendering); None means four times the start square."""
    obstacles: tuple[tuple[float, float, float], ...] = ()
    """Round obstacles (x, y, radius), relative to the arena's centre."""
    goal: tuple[float, float] | None = None
    """A goal point relative to the arena's centre, sensed by every robot; None for none."""
    dropouts: tuple[tuple[int, int], ...] = ()
    """(step, robot) pairs: robot leaves the swarm at that step."""
    formed_error: float = 0.1
    """Formation error below which the formation counts as reached."""
    formed_angle: float = 10.0
    """Lattice angular error (degrees) below which a lattice counts as reached."""
    formed_worst: float = 0.5
    """Chains: every robot must also be within this many R of its matched place."""

    def __post_init__(self) -> None:
        if self.formation not in FORMATIONS:
            raise ValueError(f"unknown formation {self.formation!r}; valid: {', '.join(FORMATIONS)}")
        for name in ("n_robots", "max_neighbours", "lifetime"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"config field {name!r} must be a positive integer, got {value!r}")
        for name in ("spacing", "robot_radius", "robot_mass", "robot_force", "v_max", "dt",
                     "start_density", "formed_error", "formed_angle", "formed_worst"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"config field {name!r} must be a positive number, got {value!r}")
        for _step, robot in self.dropouts:
            if not 0 <= robot < self.n_robots:
                raise ValueError(f"dropout robot {robot} out of range 0..{self.n_robots - 1}")

    @property
    def sensing(self) -> float:
        """Effective sensing radius."""
        return 1.5 * self.spacing if self.sensing_radius is None else self.sensing_radius

    @property
    def start_side(self) -> float:
        """Side of the start square."""
        return math.sqrt(self.n_robots * self.start_density) * self.spacing

    @property
    def arena_side(self) -> float:
        """Side of the arena."""
        return self.arena if self.arena is not None else 4.0 * self.start_side + 4.0 * self.spacing

    @property
    def obs_size(self) -> int:
        """Observation length: own id, neighbours × (present, range, bearing, id), goal, obstacle."""
        return 1 + 4 * self.max_neighbours + 3 + 3


def make_config(**overrides: Any) -> FormationConfig:
    """A config with fields replaced; unknown keys are errors listing the valid ones."""
    check_keys(FormationConfig, "formation", overrides)
    return FormationConfig(**overrides)
