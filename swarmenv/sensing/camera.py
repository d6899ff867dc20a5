"""The s-bot camera: range, bearing and colour of nearby lit LED sectors, for all robots at once."""

from __future__ import annotations

import math

import numba
import numpy as np

from swarmenv.sensing.angles import wrap
from swarmenv.sensing.grid import calm, mark

__all__ = ["CameraCache", "camera"]


class CameraCache:
    """What :func:`camera` was last given and saw, so that a robot whose own pose and whose
    neighbours' poses and LEDs are bit for bit unchanged keeps its readings (the same answers:
    nothing else enters them) instead of having them computed again: on the terrain, about one
    robot in eight, in crowds that stand still. Any call whose worlds, robots
    or camera differ from the last one's starts it afresh. One cache serves one swarm."""

    def __init__(self) -> None:
        self.key: tuple | None = None
        self.pos = self.angle = self.colour = self.pts = self.out = None
        self.reused = 0
        """Robot readings reused so far (not computed again)."""

    def _bind(self, key: tuple, b: int, n: int) -> bool:
        """Arrays for ``b`` worlds of ``n`` robots; whether they hold the last call's inputs."""
        if key == self.key:
            return True
        self.key = key
        self.pos = np.zeros((b, n, 2))
        self.angle = np.zeros((b, n))
        self.colour = np.zeros((b, n * 8), dtype=np.int64)
        self.pts = np.zeros((b, n * 8, 2))
        self.out = np.zeros((b, n, key[-1], 4))
        return False


def camera(pos: np.ndarray, angle: np.ndarray, leds: np.ndarray, radius: float, view: float = 0.5,
           k: int = 16, noise: float = 0.0, rng: np.random.Generator | None = None,
           cache: CameraCache | None = None) -> np.ndarray:
    """What every robot sees ``[B, R, k, 4]``: for the ``k`` closest lit LED sectors of other
    robots within ``view`` metres, (present, range m, bearing rad in the robot's frame,
    colour code), closest first (equal ranges: the lower robot and sector first); absent
    entries are zeros.

    ``leds[B, R, 8]`` holds colour codes (0 off). Sectors are seen through other robots
    (no occlusion). ``noise`` is the std of range (as a fraction) and bearing (radians).
    One compiled pass: a grid of cells as wide as the reach finds the robots near enough to
    matter, so the work grows with the robots and their neighbours, not their square.
    With a ``cache`` (kept from call to call) the readings of robots round which nothing moved
    are reused, in place: the answer is the same, read-only, and the cache's own, good until
    the next call with that cache (copy it to keep it); with noise, a copy of it with noise.
    """
    if noise > 0 and rng is None:
        raise ValueError("camera noise needs a seeded rng")
    b, n = pos.shape[:2]
    k_eff = min(k, n * 8)
    if k_eff <= 0:
        return np.zeros((b, n, k, 4))  # nothing to see, or nobody to see it
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    angle = np.ascontiguousarray(angle, dtype=np.float64)
    colour = np.ascontiguousarray(leds.reshape(b, n * 8), dtype=np.int64)
    spot = cache if cache is not None else CameraCache()
    known = spot._bind((b, n, float(radius), float(view), k), b, n)
    spot.reused += _kernel(pos, angle, colour, float(radius), float(view), float(view) + float(radius),
                           k_eff, spot.out, known, spot.pos, spot.angle, spot.colour, spot.pts)
    out = spot.out
    if noise > 0:
        out = out.copy()
        seen = out[..., :k_eff, 0] > 0
        scale = 1.0 + noise * rng.standard_normal((b, n, k_eff))
        turn = noise * rng.standard_normal((b, n, k_eff))
        out[..., :k_eff, 1] = np.where(seen, out[..., :k_eff, 1] * scale, 0.0)
        out[..., :k_eff, 2] = np.where(seen, out[..., :k_eff, 2] + turn, 0.0)
    elif cache is not None:
        out = out.view()
        out.flags.writeable = False  # the cache's: the next call reads and rewrites it
    return out


@numba.njit(cache=True, fastmath=False)
def _kernel(pos, angle, colour, radius, view, reach, k, out, known, was_pos, was_angle, was_colour,
            pts) -> int:
    """Each robot's ``k`` closest lit sectors of the robots in the 3 × 3 grid cells (of side
    at least ``reach``: a sector within ``view`` of robot i puts its robot's centre within
    ``view + radius``) round its own, kept sorted by range, then sector index (the order of a
    stable sort over every pair), written into ``out`` with their bearings.

    With ``known``, ``was_*`` hold the last call's inputs, ``pts`` its sector points and
    ``out`` its readings: a robot that did not move (pose, LEDs), none that moved in the cells
    round it before or now, keeps its readings there. The ``was_*`` and ``pts`` are brought
    up to date. Returns how many robots kept their readings."""
    n_worlds, n = pos.shape[:2]
    moved = np.ones(n, dtype=np.bool_)
    cell_x = np.empty(n, dtype=np.int64)
    cell_y = np.empty(n, dtype=np.int64)
    members = np.empty(n, dtype=np.int64)
    best_d = np.empty(k)
    best_idx = np.empty(k, dtype=np.int64)
    reach_sq = (reach * (1 + 1e-9) + 1e-12) ** 2  # a hair more: rounding never drops one in reach
    reused = 0
    pos_bits, angle_bits = pos.view(np.int64), angle.view(np.int64)  # compared bit for bit
    was_pos_bits, was_angle_bits = was_pos.view(np.int64), was_angle.view(np.int64)
    for w in range(n_worlds):
        for j in range(n):
            same = known and pos_bits[w, j, 0] == was_pos_bits[w, j, 0] and \
                pos_bits[w, j, 1] == was_pos_bits[w, j, 1] and angle_bits[w, j] == was_angle_bits[w, j]
            if not same:  # sector s of robot j is centred on bearing 45°·s
                for s in range(8):
                    at = angle[w, j] + s * (np.pi / 4)
                    pts[w, j * 8 + s, 0] = pos[w, j, 0] + radius * math.cos(at)
                    pts[w, j * 8 + s, 1] = pos[w, j, 1] + radius * math.sin(at)
            for s in range(8):
                same = same and colour[w, j * 8 + s] == was_colour[w, j * 8 + s]
            moved[j] = not same
        # the grid covers where the robots are and, for those that moved, where they were
        x0, y0 = pos[w, 0, 0], pos[w, 0, 1]
        x1, y1 = x0, y0
        for i in range(n):
            x0, y0 = min(x0, pos[w, i, 0]), min(y0, pos[w, i, 1])
            x1, y1 = max(x1, pos[w, i, 0]), max(y1, pos[w, i, 1])
            if known and moved[i]:
                px, py = was_pos[w, i, 0], was_pos[w, i, 1]
                x0, y0 = min(x0, px), min(y0, py)
                x1, y1 = max(x1, px), max(y1, py)
        side = reach * (1 + 1e-9) + 1e-12  # a hair wider: rounding never splits a pair in reach
        while ((x1 - x0) / side + 1) * ((y1 - y0) / side + 1) > 16 * n + 1024:
            side *= 2  # robots spread far apart: fewer, larger cells (still every pair in reach)
        nx, ny = 1, 1
        for i in range(n):
            cell_x[i] = math.floor((pos[w, i, 0] - x0) / side)
            cell_y[i] = math.floor((pos[w, i, 1] - y0) / side)
            nx, ny = max(nx, cell_x[i] + 1), max(ny, cell_y[i] + 1)
        nx = max(nx, math.floor((x1 - x0) / side) + 1)
        ny = max(ny, math.floor((y1 - y0) / side) + 1)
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
        dirty = np.zeros(nx * ny, dtype=np.bool_)  # cells a robot moved in, out of or into
        if known:
            for i in range(n):
                if moved[i]:
                    dirty[cell_y[i] * nx + cell_x[i]] = True
                    mark(dirty, was_pos[w, i, 0] - x0, was_pos[w, i, 1] - y0, side, nx, ny)
        for i in range(n):
            if known and not moved[i] and calm(dirty, cell_x[i], cell_y[i], nx, ny):
                reused += 1
                continue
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
                bearing = math.atan2(pts[w, idx, 1] - py, pts[w, idx, 0] - px) - angle[w, i]
                out[w, i, e, 0] = 1.0
                out[w, i, e, 1] = best_d[e]
                out[w, i, e, 2] = wrap(bearing)
                out[w, i, e, 3] = colour[w, idx]
            out[w, i, kept:] = 0.0
        was_pos[w] = pos[w]
        was_angle[w] = angle[w]
        was_colour[w] = colour[w]
    return reused
