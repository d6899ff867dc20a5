"""Sensor values per type, computed over all robots of all worlds from one batched cone query."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from swarmenv.morphologies import Morphology
from swarmenv.sensing.geometry import cone_query

__all__ = ["VALUE_FUNCTIONS", "Scene", "SensorBank", "SensorParams"]


@dataclass(frozen=True)
class SensorParams:
    """The numbers of the sensor value functions that are not a cone's range or opening."""

    ultrasonic_dead_zone: float = 0.2
    """Edge distance (m) within which the ultrasonic sensor reads 1."""
    colour_step: float = 0.2
    """Step between colour-ranged codes: A 1, B 2, C 3, robot 4, wall 5 steps."""

    def __post_init__(self) -> None:
        dead, step = self.ultrasonic_dead_zone, self.colour_step
        if not (isinstance(dead, (int, float)) and math.isfinite(dead) and dead >= 0):
            raise ValueError(f"ultrasonic_dead_zone must be a number >= 0, got {dead!r}")
        # the wall's code, five steps, must stay a reading in [0, 1]
        if not (isinstance(step, (int, float)) and 0 < step <= 0.2):
            raise ValueError(f"colour_step must be in (0, 0.2], got {step!r}")


@dataclass
class Scene:
    """Arrays describing ``B`` worlds at one instant, as the sensors need them."""

    robot_xy: np.ndarray
    """Robot centres ``[B, R, 2]``."""
    robot_angle: np.ndarray
    """Robot headings ``[B, R]`` in radians."""
    robot_active: np.ndarray
    """Whether each robot takes part ``[B, R]``."""
    robot_radius: float
    """Robot radius in metres."""
    block_xy: np.ndarray
    """Block centres ``[B, K, 2]``."""
    block_angle: np.ndarray
    """Block orientations ``[B, K]``."""
    block_state: np.ndarray
    """0 absent, 1 free, 2 in a construction zone ``[B, K]``."""
    block_type: np.ndarray
    """0 A, 1 B, 2 C ``[B, K]``."""
    block_need: np.ndarray
    """Robots each block needs ``[B, K]``."""
    block_size: float
    """Side of the square blocks."""
    width: float
    """Arena width."""
    height: float
    """Arena height."""
    wall_inset: float
    """How far inside the arena's edges the walls' colliding surfaces lie (their radius)."""


# One scalar function per sensor type, (dist, kind, robots_seen, need_seen, free_seen, range,
# param) -> value, where param is the type's SensorParams number (0 if it has none); dist is
# inf where nothing is seen, which the clamps turn into 0. They are numba functions so that one
# fused pass evaluates every sensor of every robot (see _values).
@numba.njit(cache=True)
def linear(d, kind, robots, need, free, rng, par):
    """proximity and colour proximity: 1 − d / range."""
    return max(1.0 - d / rng, 0.0)


@numba.njit(cache=True)
def ultrasonic(d, kind, robots, need, free, rng, par):
    """1 within the dead zone ``par``, else 1 − (d − par) / (range − par)."""
    return min(max(1.0 - (d - par) / (rng - par), 0.0), 1.0)


@numba.njit(cache=True)
def colour_code(d, kind, robots, need, free, rng, par):
    """Code of the closest object in steps of ``par``: A 1, B 2, C 3, robot 4, wall 5, none 0."""
    return par * kind


@numba.njit(cache=True)
def camera(d, kind, robots, need, free, rng, par):
    """Robots seen over the robots the seen free blocks need, capped at 1; 0 without a block."""
    if free == 0:
        return 0.0
    return min(robots / max(need, 1), 1.0)


@numba.njit(cache=True)
def construction(d, kind, robots, need, free, rng, par):
    """1 − (d / range)² to the nearest zone block."""
    q = d / rng
    return max(1.0 - q * q, 0.0)


@numba.njit(cache=True)
def detector(d, kind, robots, need, free, rng, par):
    """Sector block detector: 1 if a free block is in the sector."""
    return 1.0 if d < np.inf else 0.0


VALUE_FUNCTIONS = {
    "proximity": linear,
    "ultrasonic": ultrasonic,
    "colour_proximity": linear,
    "colour_ranged": colour_code,
    "camera": camera,
    "construction": construction,
    "sector": detector,
}
"""The value function of each sensor type (docs/construction.md, table of sensors)."""
_CODE = {name: i for i, name in enumerate(VALUE_FUNCTIONS)}


@numba.njit(parallel=True, cache=True)
def _values(code, rng, par, enabled, active, dist, kind, robots, need, free):
    n_worlds, n_robots, n_sensors = dist.shape
    out = np.zeros((n_worlds, n_robots, n_sensors), np.float32)
    for idx in numba.prange(n_worlds * n_robots):
        b = idx // n_robots
        i = idx - b * n_robots
        if not active[b, i]:
            continue
        for s in range(n_sensors):
            if not enabled[s]:
                continue
            args = (dist[b, i, s], kind[b, i, s], robots[b, i, s], need[b, i, s],
                    free[b, i, s], rng[s], par[s])
            c = code[s]
            if c == 0 or c == 2:
                v = linear(*args)
            elif c == 1:
                v = ultrasonic(*args)
            elif c == 3:
                v = colour_code(*args)
            elif c == 4:
                v = camera(*args)
            elif c == 5:
                v = construction(*args)
            else:
                v = detector(*args)
            out[b, i, s] = v
    return out


class SensorBank:
    """All sensors of a morphology, read for every robot of every world in one call."""

    def __init__(self, morphology: Morphology, params: SensorParams = SensorParams()) -> None:
        self.morphology = morphology
        self.params = params
        sensors = morphology.sensors
        self.bearing = np.radians([s.bearing for s in sensors])
        self.range = np.array([s.range_m for s in sensors])
        self.fov = np.array([s.fov_rad for s in sensors])
        self.mask = np.array([s.spec.sees for s in sensors], dtype=np.int32)
        self.code = np.array([_CODE[s.type] for s in sensors], dtype=np.int64)
        self.enabled = np.array(morphology.flags, dtype=bool)
        by_type = {"ultrasonic": params.ultrasonic_dead_zone, "colour_ranged": params.colour_step}
        self.param = np.array([by_type.get(s.type, 0.0) for s in sensors])
        for s in sensors:
            if s.type == "ultrasonic" and s.range_m <= params.ultrasonic_dead_zone:
                raise ValueError(f"an ultrasonic sensor's range ({s.range_m} m) must exceed its "
                                 f"dead zone ({params.ultrasonic_dead_zone} m)")

    def read(self, scene: Scene, contacts: tuple[float, float] | None = None):
        """Observations ``[B, R, n_sensors]`` as float32 in [0, 1]; disabled sensors read 0.

        With ``contacts=(eps, max_gap)`` returns ``(obs, gap, front_side)``, the robot–block
        contacts of :func:`swarmenv.sensing.geometry.touching` found in the same pass.
        """
        out = cone_query(
            scene.robot_xy, scene.robot_angle, scene.robot_active, scene.robot_radius,
            scene.block_xy, scene.block_angle, scene.block_state, scene.block_type,
            scene.block_need, scene.block_size, scene.width, scene.height,
            self.bearing, self.range, self.fov, self.mask, contacts=contacts,
            wall_inset=scene.wall_inset,
        )
        obs = _values(self.code, self.range, self.param, self.enabled,
                      np.ascontiguousarray(scene.robot_active, dtype=np.bool_), *out[:5])
        return obs if contacts is None else (obs, out[5], out[6])
