"""Sensor values per type, computed over all robots of all worlds from one batched cone query."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from swarmenv.morphologies import Morphology
from swarmenv.sensing.geometry import cone_query

__all__ = ["KIND_CODES", "VALUE_FUNCTIONS", "Scene", "SensorBank"]

KIND_CODES = np.array([0.0, 0.2, 0.4, 0.6, 0.8, 1.0])
"""Colour-ranged code per closest-object kind: none, A, B, C, robot, wall."""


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


# Each takes (dist, kind, robots_seen, need_seen, free_seen, range) over one type's sensors;
# dist is inf where nothing is seen, which the clamps below turn into 0.
def _linear(dist, kind, robots, need, free, rng):
    return np.maximum(1.0 - dist / rng, 0.0)


def _ultrasonic(dist, kind, robots, need, free, rng):
    near = 0.2
    return np.clip(1.0 - (dist - near) / (rng - near), 0.0, 1.0)


def _colour_code(dist, kind, robots, need, free, rng):
    return KIND_CODES[kind]


def _camera(dist, kind, robots, need, free, rng):
    return np.minimum(robots / np.maximum(need, 1), 1.0) * (free > 0)


def _construction(dist, kind, robots, need, free, rng):
    return np.maximum(1.0 - np.square(dist / rng), 0.0)


def _detector(dist, kind, robots, need, free, rng):
    return dist < np.inf


VALUE_FUNCTIONS: dict[str, Callable[..., np.ndarray]] = {
    "proximity": _linear,
    "ultrasonic": _ultrasonic,
    "colour_proximity": _linear,
    "colour_ranged": _colour_code,
    "camera": _camera,
    "construction": _construction,
    "sector": _detector,
}


class SensorBank:
    """All sensors of a morphology, read for every robot of every world in one call.

    Sensors are queried grouped by type, so that each type's value function works on a
    contiguous slice (a view, not a copy); one gather restores the morphology's order.
    """

    def __init__(self, morphology: Morphology) -> None:
        self.morphology = morphology
        sensors = morphology.sensors
        types = list(dict.fromkeys(s.type for s in sensors))
        self._perm = np.array(sorted(range(len(sensors)), key=lambda i: types.index(sensors[i].type)))
        self._inverse = np.argsort(self._perm)
        self._identity = bool((self._perm == np.arange(len(sensors))).all())
        ordered = [sensors[i] for i in self._perm]
        self.bearing = np.radians([s.bearing for s in ordered])
        self.range = np.array([s.range_m for s in ordered])
        self.fov = np.array([s.fov_rad for s in ordered])
        self.mask = np.array([s.spec.sees for s in ordered], dtype=np.int32)
        self.enabled = np.array(morphology.flags, dtype=bool)
        self._groups = []
        start = 0
        for name in types:
            n = sum(s.type == name for s in sensors)
            self._groups.append((VALUE_FUNCTIONS[name], slice(start, start + n)))
            start += n

    def read(self, scene: Scene) -> np.ndarray:
        """Observations ``[B, R, n_sensors]`` as float32 in [0, 1]; disabled sensors read 0."""
        dist, kind, robots, need, free = cone_query(
            scene.robot_xy, scene.robot_angle, scene.robot_active, scene.robot_radius,
            scene.block_xy, scene.block_angle, scene.block_state, scene.block_type,
            scene.block_need, scene.block_size, scene.width, scene.height,
            self.bearing, self.range, self.fov, self.mask,
        )
        out = np.empty(dist.shape, dtype=np.float32)
        for fn, sl in self._groups:
            out[..., sl] = fn(dist[..., sl], kind[..., sl], robots[..., sl], need[..., sl],
                              free[..., sl], self.range[sl])
        if not self._identity:
            out = out[..., self._inverse]
        if not self.enabled.all():
            out[..., ~self.enabled] = 0.0
        active = np.asarray(scene.robot_active, dtype=bool)
        if not active.all():
            out[~active] = 0.0
        return out
