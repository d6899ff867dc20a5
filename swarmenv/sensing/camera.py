"""The s-bot camera: range, bearing and colour of nearby lit LED sectors, for all robots at once."""

from __future__ import annotations

import math

import numba
import numpy as np

from swarmenv.sensing.angles import wrap

__all__ = ["camera"]


def camera(pos: np.ndarray, angle: np.ndarray, leds: np.ndarray, radius: float, view: float = 0.5,
           k: int = 16, noise: float = 0.0, rng: np.random.Generator | None = None) -> np.ndarray:
    """What every robot sees ``[B, R, k, 4]``: for the ``k`` closest lit LED sectors of other
    robots within ``view`` metres, (present, range m, bearing rad in the robot's frame,
    colour code), closest first (equal ranges: the lower robot and sector first); absent
    entries are zeros.

    ``leds[B, R, 8]`` holds colour codes (0 off). Sectors are seen through other robots
    (no occlusion). ``noise`` is the std of range (as a fraction) and bearing (radians).
    One compiled pass: a grid of cells as wide as the reach finds the robots near enough to
    matter, so the work grows with the robots and their neighbours, not their square.
    """
    if noise > 0 and rng is None:
        raise ValueError("camera noise needs a seeded rng")
    b, n = pos.shape[:2]
    k_eff = min(k, n * 8)
    out = np.zeros((b, n, k, 4))
    if k_eff <= 0:
        return out  # nothing to see, or nobody to see it
    _kernel(np.ascontiguousarray(pos, dtype=np.float64), np.ascontiguousarray(angle, dtype=np.float64),
            np.ascontiguousarray(leds.reshape(b, n * 8), dtype=np.int64), float(radius), float(view),
            float(view) + float(radius), k_eff, out)
    if noise > 0:
        seen = out[..., :k_eff, 0] > 0
        scale = 1.0 + noise * rng.standard_normal((b, n, k_eff))
        turn = noise * rng.standard_normal((b, n, k_eff))
        out[..., :k_eff, 1] = np.where(seen, out[..., :k_eff, 1] * scale, 0.0)
        out[..., :k_eff, 2] = np.where(seen, out[..., :k_eff, 2] + turn, 0.0)
    return out


@numba.njit(cache=True, fastmath=False)
def _kernel(pos, angle, colour, radius, view, reach, k, out):
    """Each robot's ``k`` closest lit sectors of the robots in the 3 × 3 grid cells (of side
    at least ``reach``: a sector within ``view`` of robot i puts its robot's centre within
    ``view + radius``) round its own, kept sorted by range, then sector index (the order of a
    stable sort over every pair), written into ``out`` with their bearings."""
    n_worlds, n = pos.shape[:2]
    pts = np.empty((n * 8, 2))
    cell_x = np.empty(n, dtype=np.int64)
    cell_y = np.empty(n, dtype=np.int64)
    members = np.empty(n, dtype=np.int64)
    best_d = np.empty(k)
    best_idx = np.empty(k, dtype=np.int64)
    reach_sq = (reach * (1 + 1e-9) + 1e-12) ** 2  # a hair more: rounding never drops one in reach
    for w in range(n_worlds):
        for j in range(n):  # sector s of robot j is centred on bearing 45°·s
            for s in range(8):
                at = angle[w, j] + s * (np.pi / 4)
                pts[j * 8 + s, 0] = pos[w, j, 0] + radius * math.cos(at)
                pts[j * 8 + s, 1] = pos[w, j, 1] + radius * math.sin(at)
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
        for i in range(n):
            c = cell_y[i] * nx + cell_x[i]
            members[fill[c]] = i
            fill[c] += 1
        for i in range(n):
            px, py = pos[w, i, 0], pos[w, i, 1]
            kept = 0
            for cy in range(max(cell_y[i] - 1, 0), min(cell_y[i] + 2, ny)):
                for cx in range(max(cell_x[i] - 1, 0), min(cell_x[i] + 2, nx)):
                    c = cy * nx + cx
                    for m in range(start[c], start[c + 1]):
                        j = members[m]
                        dx, dy = pos[w, j, 0] - px, pos[w, j, 1] - py
                        if j == i or dx * dx + dy * dy > reach_sq:
                            continue  # none of its sectors within view
                        for s in range(8):
                            idx = j * 8 + s
                            if colour[w, idx] <= 0:
                                continue
                            rx = pts[idx, 0] - px
                            ry = pts[idx, 1] - py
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
                bearing = math.atan2(pts[idx, 1] - py, pts[idx, 0] - px) - angle[w, i]
                out[w, i, e, 0] = 1.0
                out[w, i, e, 1] = best_d[e]
                out[w, i, e, 2] = wrap(bearing)
                out[w, i, e, 3] = colour[w, idx]
