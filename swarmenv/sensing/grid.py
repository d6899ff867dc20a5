"""Square-cell grids for neighbour queries in compiled code: cells, bodies by cell, moved and calm cells."""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["calm", "cell", "grid", "mark"]


@numba.njit(cache=True, fastmath=False, inline="always")
def cell(x: float, side: float, n: int) -> int:
    """A coordinate's grid cell, clamped to the grid (clamping never parts neighbours)."""
    if not x == x:
        return 0
    return min(max(math.floor(min(max(x / side, -1.0), n + 1.0)), 0), n - 1)


@numba.njit(cache=True, fastmath=False)
def grid(xy, present, side, nx, ny):
    """The present robots of each world by grid cell: CSR ``start[B, nx·ny + 1]``, ``members``."""
    n_worlds, n = present.shape
    start = np.zeros((n_worlds, nx * ny + 1), dtype=np.int64)
    members = np.empty((n_worlds, n), dtype=np.int64)
    at = np.empty(n, dtype=np.int64)
    for b in range(n_worlds):
        for i in range(n):
            at[i] = -1
            if present[b, i]:
                at[i] = cell(xy[b, i, 1], side, ny) * nx + cell(xy[b, i, 0], side, nx)
                start[b, at[i] + 1] += 1
        for c in range(nx * ny):
            start[b, c + 1] += start[b, c]
        fill = start[b, :-1].copy()
        for i in range(n):
            if at[i] >= 0:
                members[b, fill[at[i]]] = i
                fill[at[i]] += 1
    return start, members


@numba.njit(cache=True, inline="always")
def mark(dirty, x: float, y: float, side: float, nx: int, ny: int) -> None:
    """Mark in ``dirty[nx·ny]`` the cell of the point (x, y) (:func:`cell`: clamped to the grid)."""
    dirty[cell(y, side, ny) * nx + cell(x, side, nx)] = True


@numba.njit(cache=True, inline="always")
def calm(dirty, cx: int, cy: int, nx: int, ny: int) -> bool:
    """None of the 3 × 3 cells round cell (cx, cy) is marked in ``dirty[nx·ny]`` (nothing moved there)."""
    for y in range(max(cy - 1, 0), min(cy + 2, ny)):
        for x in range(max(cx - 1, 0), min(cx + 2, nx)):
            if dirty[y * nx + x]:
                return False
    return True
