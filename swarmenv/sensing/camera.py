"""The s-bot camera: range, bearing and colour of nearby lit LED sectors, for all robots at once."""

from __future__ import annotations

import math

import numba
import numpy as np

from swarmenv.sensing.pairs import distance

__all__ = ["camera", "sector_points"]


def sector_points(pos: np.ndarray, angle: np.ndarray, radius: float) -> np.ndarray:
    """World positions ``[B, R, 8, 2]`` of each robot's 8 LED sectors (sector ``s`` is
    centred on bearing 45°·s, counter-clockwise from the front)."""
    at = angle[..., None] + np.arange(8) * (np.pi / 4)
    return pos[..., None, :] + radius * np.stack([np.cos(at), np.sin(at)], -1)


DENSE_UP_TO = 32
"""Robots a world up to which the camera compares every robot with every LED sector at once;
above it a grid of cells as wide as the reach finds the robots near enough to matter (the same
readings, bit for bit)."""


def camera(pos: np.ndarray, angle: np.ndarray, leds: np.ndarray, radius: float, view: float = 0.5,
           k: int = 16, noise: float = 0.0, rng: np.random.Generator | None = None) -> np.ndarray:
    """What every robot sees ``[B, R, k, 4]``: for the ``k`` closest lit LED sectors of other
    robots within ``view`` metres, (present, range m, bearing rad in the robot's frame,
    colour code), closest first (equal ranges: the lower robot and sector first); absent
    entries are zeros.

    ``leds[B, R, 8]`` holds colour codes (0 off). Sectors are seen through other robots
    (no occlusion). ``noise`` is the std of range (as a fraction) and bearing (radians).
    """
    b, n = pos.shape[:2]
    k_eff = min(k, n * 8)
    pts = sector_points(pos, angle, radius).reshape(b, n * 8, 2)
    colour = leds.reshape(b, n * 8)
    if n <= DENSE_UP_TO:
        d, r, col = _all_pairs(pos, pts, colour, view, k_eff)
    else:
        d, r, col = _near_pairs(pos, pts, colour, view, radius, k_eff)
    present = np.isfinite(d)
    bearing = np.arctan2(r[..., 1], r[..., 0]) - angle[..., None]
    bearing = np.mod(bearing + np.pi, 2 * np.pi) - np.pi
    if noise > 0:
        if rng is None:
            raise ValueError("camera noise needs a seeded rng")
        d = d * (1.0 + noise * rng.standard_normal(d.shape))
        bearing = bearing + noise * rng.standard_normal(bearing.shape)
    out = np.zeros((b, n, k, 4))
    out[..., :k_eff, 0] = present
    out[..., :k_eff, 1] = np.where(present, d, 0.0)
    out[..., :k_eff, 2] = np.where(present, bearing, 0.0)
    out[..., :k_eff, 3] = np.where(present, col, 0)
    return out


def _all_pairs(pos, pts, colour, view: float, k_eff: int):
    """Range ``[B, R, k]`` (inf where absent), offset ``[B, R, k, 2]`` and colour of the
    closest sectors, every robot against every sector."""
    n = pos.shape[1]
    rel = pts[:, None, :, :] - pos[:, :, None, :]  # [B, R, R·8, 2]
    dist = distance(rel)
    owner = np.repeat(np.arange(n), 8)
    mine = owner[None, None, :] == np.arange(n)[None, :, None]
    visible = (colour[:, None, :] > 0) & (dist <= view) & ~mine
    dist = np.where(visible, dist, np.inf)
    near = np.argsort(dist, axis=-1, kind="stable")[..., :k_eff]
    d = np.take_along_axis(dist, near, -1)
    r = np.take_along_axis(rel, near[..., None].repeat(2, -1), 2)
    col = np.take_along_axis(np.broadcast_to(colour[:, None, :], dist.shape), near, -1)
    return d, r, col


def _near_pairs(pos, pts, colour, view: float, radius: float, k_eff: int):
    """As :func:`_all_pairs`, over the robot pairs whose centres are within reach only: a
    sector of robot j within ``view`` of robot i puts j's centre within ``view + radius``."""
    b, n = pos.shape[:2]
    d = np.full((b, n, k_eff), np.inf)
    r = np.zeros((b, n, k_eff, 2))
    col = np.zeros((b, n, k_eff), dtype=np.int64)
    _near_kernel(np.ascontiguousarray(pos, dtype=np.float64), np.ascontiguousarray(pts),
                 np.ascontiguousarray(colour, dtype=np.int64), view, view + radius, d, r, col)
    return d, r, col.astype(colour.dtype)


@numba.njit(cache=True, fastmath=False)
def _near_kernel(pos, pts, colour, view, reach, d, r, col):
    """Each robot's ``k`` closest lit sectors of the robots in the 3 × 3 grid cells (of side
    at least ``reach``) round its own, kept sorted by range, then sector index: the order of the
    stable sort over every pair, and ``distance``'s arithmetic."""
    n_worlds, n = pos.shape[:2]
    k = d.shape[2]
    cell_x = np.empty(n, dtype=np.int64)
    cell_y = np.empty(n, dtype=np.int64)
    for w in range(n_worlds):
        x0, y0 = pos[w, 0, 0], pos[w, 0, 1]
        for i in range(n):
            x0, y0 = min(x0, pos[w, i, 0]), min(y0, pos[w, i, 1])
        x1, y1 = x0, y0
        for i in range(n):
            x1, y1 = max(x1, pos[w, i, 0]), max(y1, pos[w, i, 1])
        side = reach * (1 + 1e-9) + 1e-12  # a hair wider: rounding never splits a pair in reach
        while ((x1 - x0) / side + 1) * ((y1 - y0) / side + 1) > 16 * n + 1024:
            side *= 2  # robots spread far apart: fewer, larger cells (still every pair in reach)
        nx, ny = 1, 1
        for i in range(n):
            cell_x[i] = math.floor((pos[w, i, 0] - x0) / side)
            cell_y[i] = math.floor((pos[w, i, 1] - y0) / side)
            nx, ny = max(nx, cell_x[i] + 1), max(ny, cell_y[i] + 1)
        start = np.zeros(nx * ny + 1, dtype=np.int64)  # robots by cell: counting sort
        for i in range(n):
            start[cell_y[i] * nx + cell_x[i] + 1] += 1
        for c in range(nx * ny):
            start[c + 1] += start[c]
        fill = start[:-1].copy()
        members = np.empty(n, dtype=np.int64)
        for i in range(n):
            c = cell_y[i] * nx + cell_x[i]
            members[fill[c]] = i
            fill[c] += 1
        for i in range(n):
            px, py = pos[w, i, 0], pos[w, i, 1]
            kept = 0
            best_d = d[w, i]
            best_idx = np.empty(k, dtype=np.int64)
            for cy in range(max(cell_y[i] - 1, 0), min(cell_y[i] + 2, ny)):
                for cx in range(max(cell_x[i] - 1, 0), min(cell_x[i] + 2, nx)):
                    c = cy * nx + cx
                    for m in range(start[c], start[c + 1]):
                        j = members[m]
                        if j == i:
                            continue
                        for s in range(8):
                            idx = j * 8 + s
                            if colour[w, idx] <= 0:
                                continue
                            rx = pts[w, idx, 0] - px
                            ry = pts[w, idx, 1] - py
                            dist = np.sqrt(rx * rx + ry * ry)
                            if not dist <= view:
                                continue
                            if kept == k and (dist > best_d[k - 1] or
                                              (dist == best_d[k - 1] and idx > best_idx[k - 1])):
                                continue
                            at = kept if kept < k else k - 1  # insert, the worst falling off
                            while at > 0 and (best_d[at - 1] > dist or
                                              (best_d[at - 1] == dist and best_idx[at - 1] > idx)):
                                if at < k:
                                    best_d[at] = best_d[at - 1]
                                    best_idx[at] = best_idx[at - 1]
                                at -= 1
                            best_d[at] = dist
                            best_idx[at] = idx
                            kept = min(kept + 1, k)
            for e in range(kept):
                idx = best_idx[e]
                r[w, i, e, 0] = pts[w, idx, 0] - px
                r[w, i, e, 1] = pts[w, idx, 1] - py
                col[w, i, e] = colour[w, idx]
