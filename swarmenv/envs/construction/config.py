"""Collective-construction task parameters: one frozen dataclass and the named presets."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from swarmenv.envs.common import check_keys
from swarmenv.envs.construction.schema import LEVEL3_SCHEMA, Schema, side_table
from swarmenv.sensing.sensors import SensorParams
from swarmenv.sim.world import RobotSpec

__all__ = ["PRESETS", "ConstructionConfig", "make_config"]


@dataclass(frozen=True)
class ConstructionConfig:
    """Every number of the construction task (docs/construction.md); presets are instances."""

    width: float = 20.0
    """Arena width in metres."""
    height: float = 20.0
    """Arena height in metres."""
    wall_radius: float = 0.05
    """Radius of the wall segments along the arena's edges: their surfaces lie this far inside."""
    dt: float = 0.1
    """Seconds per environment step."""
    substeps: int = 1
    """Physics sub-steps per environment step."""
    solver_iterations: int = 10
    """pymunk solver iterations per sub-step."""
    lifetime: int = 1000
    """Steps per episode; the episode truncates after this many."""
    n_robots: int = 15
    """Robots per team."""
    robot_radius: float = 0.15
    """Robot radius in metres."""
    robot_mass: float = 0.7
    """Robot mass in kilograms."""
    robot_speed: float = 0.5
    """Top speed in m/s (both wheels at full drive)."""
    wheel_base: float = 0.225
    """Distance between the wheels in metres."""
    robot_force: float = 5.0
    """Largest force a robot can push with (N), F_robot in docs/construction.md."""
    robot_area: tuple[float, float, float, float] | None = None
    """Start area (x0, y0, x1, y1) for robots; None means the whole arena."""
    n_a: int = 5
    """Blocks of type A (blue)."""
    n_b: int = 5
    """Blocks of type B (green)."""
    n_c: int = 5
    """Blocks of type C (red)."""
    block_need: tuple[int, int, int] = (1, 2, 3)
    """Robots needed to move an A, B and C block."""
    cooperation: bool = True
    """False makes every block need one robot (the no-cooperation variant)."""
    block_size: float = 1.0
    """Side of the square blocks in metres."""
    block_mass: float = 2.0
    """Mass of a block in kilograms."""
    friction_margin: float = 0.5
    """Block ground friction is (k − margin)·robot_force for a block needing k robots."""
    friction_torque_arm: float = 0.5
    """Ground friction torque of a block is its friction force times this arm (m)."""
    connect_distance: float = 0.35
    """Edge-to-edge distance within which pushed blocks connect (m)."""
    max_zones: int = 3
    """Most construction zones per world."""
    schema: Schema | None = None
    """Which types may join which sides; None lets any side join any side."""
    attach: bool = True
    """Robots attach to the block side they touch; False is pure pushing."""
    attach_timeout: float = 35.0
    """Seconds a robot stays attached without its block reaching its quota."""
    backoff: float = 1.0
    """Seconds a robot reverses after letting go."""
    touch_distance: float = 0.02
    """Gap (m) at which a robot's front counts as touching a block."""
    placement_clearance: float = 0.1
    """Minimum gap between objects (and to walls) in a random layout (m)."""
    fitness: str = "construction"
    """'construction' (weighted blocks in zones) or 'watson' (the minimal-sensor study)."""
    type_weights: tuple[float, float, float] = (0.3, 0.6, 1.0)
    """Fitness weight of an A, B and C block in a zone."""
    sensing: SensorParams = field(default_factory=SensorParams)
    """The sensors' dead zone and code step (the cones' ranges come from the morphology)."""

    def __post_init__(self) -> None:
        positive = ("width", "height", "dt", "robot_radius", "robot_mass", "robot_speed",
                    "wheel_base", "robot_force", "block_size", "block_mass")
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"config field {name!r} must be a positive number, got {value!r}")
        if not (isinstance(self.wall_radius, (int, float)) and math.isfinite(self.wall_radius)
                and 0 <= 2 * self.wall_radius < min(self.width, self.height)):
            raise ValueError(f"wall_radius must be >= 0 and leave room inside the arena, "
                             f"got {self.wall_radius!r}")
        if not isinstance(self.sensing, SensorParams):
            raise TypeError(f"sensing must be a SensorParams, got {type(self.sensing).__name__}")
        for name in ("substeps", "solver_iterations", "lifetime", "n_robots"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"config field {name!r} must be a positive integer, got {value!r}")
        for name in ("n_a", "n_b", "n_c", "max_zones"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 0:
                raise ValueError(f"config field {name!r} must be an integer >= 0, got {value!r}")
        if self.n_blocks == 0:
            raise ValueError("the task needs at least one block (n_a + n_b + n_c > 0)")
        if len(self.block_need) != 3 or any(int(k) < 1 for k in self.block_need):
            raise ValueError(f"block_need must be three integers >= 1, got {self.block_need!r}")
        if self.fitness not in ("construction", "watson"):
            raise ValueError(
                f"unknown fitness {self.fitness!r}; valid: 'construction', 'watson'"
            )
        side_table(self.schema)  # validates the schema's names

    @property
    def n_blocks(self) -> int:
        """Blocks per world."""
        return self.n_a + self.n_b + self.n_c

    @property
    def needs(self) -> tuple[int, int, int]:
        """Robots each type needs, after the cooperation switch."""
        return tuple(int(k) for k in self.block_need) if self.cooperation else (1, 1, 1)

    @property
    def robot(self) -> RobotSpec:
        """The robots' physical parameters."""
        return RobotSpec(self.robot_radius, self.robot_mass, self.robot_speed, self.wheel_base,
                         self.robot_force)

    @classmethod
    def field_names(cls) -> list[str]:
        """Every valid configuration key."""
        return [f.name for f in dataclasses.fields(cls)]


PRESETS: dict[str, ConstructionConfig] = {
    "level1": ConstructionConfig(n_a=15, n_b=0, n_c=0),
    "level2": ConstructionConfig(n_a=5, n_b=5, n_c=5),
    "level3": ConstructionConfig(n_a=5, n_b=5, n_c=5, schema=LEVEL3_SCHEMA),
    # Minimal-sensor study: a 100 × 100 arena, one unit a step at most (10 m/s at dt 0.1,
    # sub-stepped so robots do not tunnel through blocks), bigger robots and blocks.
    "watson": ConstructionConfig(
        width=100.0, height=100.0, lifetime=120, n_robots=30, robot_radius=0.5,
        robot_speed=10.0, wheel_base=0.75, robot_force=50.0, substeps=4, block_size=2.0,
        block_mass=4.0, robot_area=(40.0, 40.0, 60.0, 60.0), n_a=10, n_b=10, n_c=0,
        friction_torque_arm=1.0, fitness="watson",
    ),
}


def make_config(preset: str | ConstructionConfig = "level3", **overrides: Any) -> ConstructionConfig:
    """A preset (by name or instance) with fields replaced; unknown keys are errors."""
    if isinstance(preset, str):
        if preset not in PRESETS:
            raise ValueError(f"unknown construction preset {preset!r}; valid: {', '.join(PRESETS)}")
        base = PRESETS[preset]
    else:
        base = preset
    check_keys(ConstructionConfig, "construction", overrides)
    return dataclasses.replace(base, **overrides)
