"""The object sensor: whether a round object lies close ahead of each robot, all robots at once."""

from __future__ import annotations

import math

import numba
import numpy as np

from swarmenv._jit import NO_NRT
from swarmenv.sensing.angles import wrap
from swarmenv.sensing.grid import cell, grid

__all__ = ["objects_ahead"]


def objects_ahead(pos: np.ndarray, angle: np.ndarray, objects: np.ndarray, radius: float,
                  object_radius: float, reach: float, cone: float,
                  arena: tuple[float, float]) -> np.ndarray:
    """Whether each robot ``[B, R]`` (``pos [B, R, 2]``, ``angle [B, R]``, ``radius``) detects
    an object of ``objects [B, K, 2]`` (discs of ``object_radius``): the object's rim within
    ``reach`` of the robot's rim and the bearing of its centre within ``cone`` of the front.

    Objects are binned in a grid of cells as wide as a detection can reach over the
    ``arena`` (width, height; objects outside it fall into its edge cells), so each robot
    measures only the objects of the 3 × 3 cells round its own.
    """
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    angle = np.ascontiguousarray(angle, dtype=np.float64)
    objects = np.ascontiguousarray(objects, dtype=np.float64)
    if angle.ndim != 2 or pos.shape != (*angle.shape, 2):
        raise ValueError(f"pos must be [B, R, 2] and angle [B, R], got {pos.shape} and {angle.shape}")
    if objects.ndim != 3 or objects.shape[0] != angle.shape[0] or objects.shape[2] != 2:
        raise ValueError(f"objects must be [B, K, 2] for {angle.shape[0]} worlds, got {objects.shape}")
    side = (float(reach) + float(radius) + float(object_radius)) * (1 + 1e-9) + 1e-12
    nx, ny = math.floor(arena[0] / side) + 1, math.floor(arena[1] / side) + 1
    start, members = grid(objects, np.ones(objects.shape[:2], dtype=np.bool_), side, nx, ny)
    out = np.zeros(angle.shape, dtype=np.bool_)
    _kernel(pos, angle, objects, float(radius), float(object_radius), float(reach), float(cone),
            side, nx, ny, start, members, out)
    return out


@numba.njit(cache=True, fastmath=False, **NO_NRT)
def _kernel(pos, angle, objects, radius, object_radius, reach, cone, side, nx, ny, start, members,
            out) -> None:
    for w in range(pos.shape[0]):
        for i in range(pos.shape[1]):
            px, py = pos[w, i, 0], pos[w, i, 1]
            if px == px and py == py:
                out[w, i] = _sees(w, px, py, angle[w, i], objects, radius, object_radius, reach, cone,
                                  side, nx, ny, start, members)


@numba.njit(cache=True, fastmath=False, inline="always")
def _sees(w, px, py, heading, objects, radius, object_radius, reach, cone, side, nx, ny, start,
          members) -> bool:
    """Whether the robot at (px, py) heading ``heading`` detects an object of world ``w``."""
    cx, cy = cell(px, side, nx), cell(py, side, ny)
    for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
        for gx in range(max(cx - 1, 0), min(cx + 2, nx)):
            c = gy * nx + gx
            for m in range(start[w, c], start[w, c + 1]):
                j = members[w, m]
                rx, ry = objects[w, j, 0] - px, objects[w, j, 1] - py
                gap = np.sqrt(rx * rx + ry * ry) - radius - object_radius
                if gap <= reach and abs(wrap(math.atan2(ry, rx) - heading)) <= cone:
                    return True  # one is enough
    return False
