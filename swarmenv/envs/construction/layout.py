"""Random starting layouts: blocks and robots placed uniformly without overlap."""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from swarmenv.envs.construction.config import ConstructionConfig

__all__ = ["Layout", "sample_layout"]

_MAX_TRIES = 100_000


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


@numba.njit(cache=True)
def _accept(cand: np.ndarray, placed: np.ndarray, gap: np.ndarray, radius: float,
            clearance: float, n: int, out: np.ndarray, k: int) -> int:
    """Greedily accept candidates that keep clear of everything placed; returns the count."""
    p = placed.shape[0]
    for c in range(cand.shape[0]):
        if k == n:
            break
        x, y = cand[c, 0], cand[c, 1]
        ok = True
        for j in range(p + k):
            if j < p:
                dx, dy, need = x - placed[j, 0], y - placed[j, 1], gap[j] + radius + clearance
            else:
                dx, dy, need = x - out[j - p, 0], y - out[j - p, 1], 2 * radius + clearance
            if dx * dx + dy * dy < need * need:
                ok = False
                break
        if ok:
            out[k, 0], out[k, 1] = x, y
            k += 1
    return k


def _place(rng: np.random.Generator, n: int, radius: float, area: tuple[float, float, float, float],
           centres: list[np.ndarray], radii: list[float], clearance: float, what: str) -> np.ndarray:
    x0, y0, x1, y1 = area
    lo = np.array([x0 + radius + clearance, y0 + radius + clearance])
    hi = np.array([x1 - radius - clearance, y1 - radius - clearance])
    if np.any(hi <= lo):
        raise ValueError(f"the area {area} is too small to hold a {what} of radius {radius}")
    placed = np.array(centres, dtype=float).reshape(-1, 2)
    gap = np.array(radii, dtype=float)
    out = np.empty((n, 2))
    k, tries = 0, 0
    while k < n:
        if tries >= _MAX_TRIES:
            raise ValueError(f"could not place {n} {what}s without overlap; use a bigger arena")
        # candidates drawn in batches, accepted in order: uniform placement without overlap
        cand = rng.uniform(lo, hi, (4 * (n - k) + 8, 2))
        tries += len(cand)
        k = _accept(cand, placed, gap, radius, clearance, n, out, k)
    centres.extend(out)
    radii.extend([radius] * n)
    return out


def sample_layout(config: ConstructionConfig, rng: np.random.Generator) -> Layout:
    """A random layout for ``config``: blocks anywhere, robots in their start area.

    Clearances are kept to the walls' colliding surfaces, ``wall_radius`` inside the edges.
    """
    w = config.wall_radius
    arena = (w, w, config.width - w, config.height - w)
    centres: list[np.ndarray] = []
    radii: list[float] = []
    block_r = config.block_size * np.sqrt(0.5)
    types = np.repeat(np.arange(3, dtype=np.int8), (config.n_a, config.n_b, config.n_c))
    block_xy = _place(rng, len(types), block_r, arena, centres, radii,
                      config.placement_clearance, "block")
    block_angle = rng.uniform(-np.pi, np.pi, len(types))
    x0, y0, x1, y1 = config.robot_area or arena
    area = (max(x0, arena[0]), max(y0, arena[1]), min(x1, arena[2]), min(y1, arena[3]))
    robot_xy = _place(rng, config.n_robots, config.robot_radius, area, centres, radii,
                      config.placement_clearance, "robot")
    robot_angle = rng.uniform(-np.pi, np.pi, config.n_robots)
    return Layout(robot_xy, robot_angle, block_xy, block_angle, types)
