"""Random starting layouts: blocks and robots placed uniformly without overlap."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmenv.envs.construction.config import ConstructionConfig

__all__ = ["Layout", "sample_layout"]

_MAX_TRIES = 10_000


@dataclass(frozen=True)
class Layout:
    """Where everything starts in one world."""

    robot_xy: np.ndarray
    """Robot centres ``[R, 2]``."""
    robot_angle: np.ndarray
    """Robot headings ``[R]``."""
    block_xy: np.ndarray
    """Block centres ``[K, 2]``."""
    block_angle: np.ndarray
    """Block orientations ``[K]``."""
    block_type: np.ndarray
    """Block types ``[K]`` (0 A, 1 B, 2 C), in the order A…, B…, C…."""


def _place(rng: np.random.Generator, n: int, radius: float, area: tuple[float, float, float, float],
           centres: list[np.ndarray], radii: list[float], clearance: float, what: str) -> np.ndarray:
    x0, y0, x1, y1 = area
    lo = np.array([x0 + radius + clearance, y0 + radius + clearance])
    hi = np.array([x1 - radius - clearance, y1 - radius - clearance])
    if np.any(hi <= lo):
        raise ValueError(f"the area {area} is too small to hold a {what} of radius {radius}")
    out = np.empty((n, 2))
    for i in range(n):
        for _ in range(_MAX_TRIES):
            p = rng.uniform(lo, hi)
            if all(np.hypot(*(p - c)) >= r + radius + clearance
                   for c, r in zip(centres, radii, strict=True)):
                break
        else:
            raise ValueError(f"could not place {n} {what}s without overlap; use a bigger arena")
        out[i] = p
        centres.append(p)
        radii.append(radius)
    return out


def sample_layout(config: ConstructionConfig, rng: np.random.Generator) -> Layout:
    """A random layout for ``config``: blocks anywhere, robots in their start area."""
    arena = (0.0, 0.0, config.width, config.height)
    centres: list[np.ndarray] = []
    radii: list[float] = []
    block_r = config.block_size * np.sqrt(0.5)
    types = np.repeat(np.arange(3, dtype=np.int8), (config.n_a, config.n_b, config.n_c))
    block_xy = _place(rng, len(types), block_r, arena, centres, radii,
                      config.placement_clearance, "block")
    block_angle = rng.uniform(-np.pi, np.pi, len(types))
    robot_xy = _place(rng, config.n_robots, config.robot_radius, config.robot_area or arena,
                      centres, radii, config.placement_clearance, "robot")
    robot_angle = rng.uniform(-np.pi, np.pi, config.n_robots)
    return Layout(robot_xy, robot_angle, block_xy, block_angle, types)
