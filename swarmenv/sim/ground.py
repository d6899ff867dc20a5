"""The arena floor as a map of regions (floor, hole, reflective, bar codes, pipes): vectorised queries."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numba
import numpy as np

from swarmenv.sim.render import Polygon

__all__ = ["FLOOR", "GROUND_NAMES", "GROUND_RGB", "HOLE", "LEFT_BAR", "PIPE", "REFLECTIVE",
           "RIGHT_BAR", "SENSOR_BEARINGS", "GroundMap", "SensorCache", "cell_of", "clip_to_disc",
           "grid_arrays", "on_strip"]

FLOOR, HOLE, REFLECTIVE, LEFT_BAR, RIGHT_BAR, PIPE = range(6)
GROUND_NAMES = ("floor", "hole", "reflective", "left-bar", "right-bar", "pipe")
"""Name of each ground code."""
GROUND_RGB = ((150, 150, 150), (15, 15, 15), (250, 250, 250), (230, 150, 40), (60, 140, 230),
              (150, 90, 40))
"""How each ground code is drawn: grey floor, black hole, white reflective, bar codes, pipes."""
SENSOR_BEARINGS = (0.0, math.pi, math.pi / 2, -math.pi / 2)
"""The four ground sensors, front, back, left, right, as bearings in the robot's frame."""

Rect = tuple[float, float, float, float]
"""An axis-aligned rectangle ``(x0, y0, x1, y1)`` in metres."""


def clip_to_disc(a: np.ndarray, b: np.ndarray, centre: np.ndarray,
                 radius: float) -> tuple[np.ndarray, np.ndarray]:
    """The parts of segments ``a[S, 2] → b[S, 2]`` inside discs round ``centre[M, 2]``.

    Returns their end points ``[M, S, 2, 2]`` and whether each segment meets each disc
    ``[M, S]`` (the end points of a segment that misses are meaningless).
    """
    d = (b - a)[None]                                # [1, S, 2]
    f = a[None] - centre[:, None]                    # [M, S, 2]
    dd = np.maximum((d * d).sum(-1), 1e-18)
    # |f + t·d|² = r² for t, the segment's parameter
    half_b = (f * d).sum(-1) / dd
    disc = half_b ** 2 - ((f * f).sum(-1) - radius ** 2) / dd
    root = np.sqrt(np.maximum(disc, 0.0))
    t0 = np.clip(-half_b - root, 0.0, 1.0)
    t1 = np.clip(-half_b + root, 0.0, 1.0)
    meets = (disc > 0.0) & (t1 > t0)
    ends = a[None, :, None] + np.stack([t0, t1], -1)[..., None] * d[:, :, None]
    return ends, meets


@numba.njit(cache=True, fastmath=False)
def _cell_index(rects: np.ndarray, x0: float, y0: float, side: float, nx: int,
                ny: int) -> tuple[np.ndarray, np.ndarray]:
    """The rectangles ``[K, 4]`` overlapping each cell of an ``nx × ny`` grid of ``side``
    from ``(x0, y0)``, in their order: CSR ``start[nx·ny + 1]``, ``members``."""
    count = np.zeros(nx * ny + 1, dtype=np.int64)
    for pass_ in range(2):
        members = np.empty(count[-1], dtype=np.int64)
        fill = count[:-1].copy()
        for k in range(rects.shape[0]):
            ix0 = min(max(math.floor((rects[k, 0] - x0) / side), 0), nx - 1)
            ix1 = min(max(math.floor((rects[k, 2] - x0) / side), 0), nx - 1)
            iy0 = min(max(math.floor((rects[k, 1] - y0) / side), 0), ny - 1)
            iy1 = min(max(math.floor((rects[k, 3] - y0) / side), 0), ny - 1)
            for iy in range(iy0, iy1 + 1):
                for ix in range(ix0, ix1 + 1):
                    c = iy * nx + ix
                    if pass_ == 0:
                        count[c + 1] += 1
                    else:
                        members[fill[c]] = k
                        fill[c] += 1
        if pass_ == 0:
            for c in range(nx * ny):
                count[c + 1] += count[c]
    return count, members


@numba.njit(cache=True, fastmath=False)
def cell_of(x: float, y: float, x0, y0, side, nx, ny) -> int:
    """The grid cell holding a point, −1 outside the grid (or not a finite point)."""
    if not (math.isfinite(x) and math.isfinite(y)) or nx == 0:
        return -1
    ix = math.floor((x - x0) / side)
    iy = math.floor((y - y0) / side)
    return iy * nx + ix if 0 <= ix < nx and 0 <= iy < ny else -1


@numba.njit(cache=True, fastmath=False, inline="always")
def on_strip(x: float, y: float, q: int, pipe_a, pipe_b, pipe_radius) -> bool:
    """Whether (x, y) lies on pipe ``q``'s strip: ``_strip_gap``'s arithmetic, at most 0."""
    d0, d1 = pipe_b[q, 0] - pipe_a[q, 0], pipe_b[q, 1] - pipe_a[q, 1]
    t = ((x - pipe_a[q, 0]) * d0 + (y - pipe_a[q, 1]) * d1) / max(d0 * d0 + d1 * d1, 1e-18)
    if t < 0.0 or t > 1.0:
        return False
    r0, r1 = x - (pipe_a[q, 0] + t * d0), y - (pipe_a[q, 1] + t * d1)
    return np.sqrt(r0 * r0 + r1 * r1) - pipe_radius[q] <= 0.0


@numba.njit(cache=True, fastmath=False)
def _paint_all(x, y, out, codes, rects, x0, y0, side, nx, ny, start, members, pipe_a, pipe_b,
               pipe_radius, px0, py0, pside, pnx, pny, pstart, pmembers) -> None:
    """``out[j]``: the ground code at point j, ``ground_at``'s answer: the last painted region
    of its cell that holds it, unless it lies on the strip of a pipe whose box holds its cell
    (``_strip_gap``'s arithmetic, at most 0). The lookups are written in the loop over the
    points: a call a point, taking the map's arrays, cost five times the lookup itself."""
    for j in range(x.shape[0]):
        px, py = x[j], y[j]
        code = FLOOR
        c = cell_of(px, py, x0, y0, side, nx, ny)
        if c >= 0:
            for m in range(start[c], start[c + 1]):
                k = members[m]
                if px >= rects[k, 0] and px < rects[k, 2] and py >= rects[k, 1] and py < rects[k, 3]:
                    code = codes[k]
        c = cell_of(px, py, px0, py0, pside, pnx, pny)
        if c >= 0:
            for m in range(pstart[c], pstart[c + 1]):
                if on_strip(px, py, pmembers[m], pipe_a, pipe_b, pipe_radius):
                    code = PIPE
                    break
        out[j] = code


@numba.njit(cache=True, fastmath=False)
def _sense_all(x, y, angle, reach, bearings, out, known, was_x, was_y, was_angle, codes, rects,
               x0, y0, side, nx, ny, start, members, pipe_a, pipe_b, pipe_radius, px0, py0, pside,
               pnx, pny, pstart, pmembers) -> int:
    """``out[j, s]``: the code under the point ``reach`` from robot j's centre at ``bearings[s]``
    from its heading (``GroundMap.sensors``). With ``known``, a robot whose pose is bit for bit
    its last one (``was_*``) keeps the codes ``out[j]`` holds; ``was_*`` are then brought up to
    date. Returns how many robots kept theirs."""
    xb, yb, ab = x.view(np.int64), y.view(np.int64), angle.view(np.int64)
    wxb, wyb, wab = was_x.view(np.int64), was_y.view(np.int64), was_angle.view(np.int64)
    n_s = bearings.shape[0]
    qx, qy = np.empty(x.shape[0] * n_s), np.empty(x.shape[0] * n_s)  # the points to read
    rows = np.empty(x.shape[0], dtype=np.int64)
    kept = m = 0
    for j in range(x.shape[0]):
        if known and xb[j] == wxb[j] and yb[j] == wyb[j] and ab[j] == wab[j]:
            kept += 1
            continue
        rows[m] = j
        for s in range(n_s):
            at = angle[j] + bearings[s]
            qx[m * n_s + s] = x[j] + reach * math.cos(at)
            qy[m * n_s + s] = y[j] + reach * math.sin(at)
        m += 1
    read = np.empty(m * n_s, dtype=out.dtype)
    _paint_all(qx[:m * n_s], qy[:m * n_s], read, codes, rects, x0, y0, side, nx, ny, start, members,
               pipe_a, pipe_b, pipe_radius, px0, py0, pside, pnx, pny, pstart, pmembers)
    for r in range(m):
        for s in range(n_s):
            out[rows[r], s] = read[r * n_s + s]
    if known:
        was_x[:], was_y[:], was_angle[:] = x, y, angle
    return kept


@numba.njit(cache=True, fastmath=False)
def _within(x, y, reach, out, rects, x0, y0, side, nx, ny, start, members) -> None:
    """``out[j]``: whether point ``j`` lies nearer than ``reach`` to one of the rectangles,
    ``hole_distance``'s arithmetic, the grid's rectangles being grown by at least ``reach``."""
    for j in range(x.shape[0]):
        if not (math.isfinite(x[j]) and math.isfinite(y[j])):
            continue
        ix = math.floor((x[j] - x0) / side)
        iy = math.floor((y[j] - y0) / side)
        if not (0 <= ix < nx and 0 <= iy < ny):
            continue
        c = iy * nx + ix
        for m in range(start[c], start[c + 1]):
            k = members[m]
            dx = max(max(rects[k, 0] - x[j], x[j] - rects[k, 2]), 0.0)
            dy = max(max(rects[k, 1] - y[j], y[j] - rects[k, 3]), 0.0)
            if np.sqrt(dx * dx + dy * dy) < reach:
                out[j] = True
                break


def grid_arrays(grid: _Grid | None) -> tuple:
    """A grid's arrays for a kernel; an empty grid (no cells) for none."""
    if grid is None:
        return 0.0, 0.0, 1.0, 0, 0, np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int64)
    return grid.args()


class _Grid:
    """Rectangles indexed by the cells of a uniform grid over their bounding box."""

    def __init__(self, rects: np.ndarray) -> None:
        lo, hi = rects[:, :2].min(0), rects[:, 2:].max(0)
        span = np.maximum(hi - lo, 1e-9)
        # about four cells a rectangle, never more than a million
        self.side = float(max(math.sqrt(span[0] * span[1] / (4 * len(rects))), span.max() / 1000, 1e-9))
        self.x0, self.y0 = float(lo[0]), float(lo[1])
        self.nx = math.floor(span[0] / self.side) + 1
        self.ny = math.floor(span[1] / self.side) + 1
        self.start, self.members = _cell_index(rects, self.x0, self.y0, self.side, self.nx, self.ny)

    def args(self) -> tuple:
        return self.x0, self.y0, self.side, self.nx, self.ny, self.start, self.members


class SensorCache:
    """The ground codes :meth:`GroundMap.sensors` last read under each robot, kept while its
    pose is bit for bit unchanged: they depend on nothing else (the ground does not change).
    One cache serves one map and one swarm; another swarm size or reach starts it afresh."""

    def __init__(self) -> None:
        self.key: tuple | None = None
        self.x = self.y = self.angle = self.out = None
        self.reused = 0
        """Robot readings reused so far (not computed again)."""


class GroundMap:
    """A floor of ``width × height`` metres painted with rectangles and crossed by pipes.

    Every point is floor unless a region covers it; regions are painted in order, so a
    later one lies over an earlier one. Pipes are straight, round bars lying across holes:
    from above a pipe covers a strip of its diameter (code ``PIPE``, over everything), and
    it carries a robot only along its top line (see :mod:`swarmenv.sim.support`). Points
    beyond the arena's edge read as floor: walls keep robots off them.
    """

    def __init__(self, width: float, height: float,
                 regions: Sequence[tuple[int, Rect]] = (),
                 pipes: Sequence[tuple[tuple[float, float], tuple[float, float], float]] = ()) -> None:
        self.width, self.height = float(width), float(height)
        self.codes = np.array([c for c, _ in regions], dtype=np.int8)
        """Code of each region ``[K]``, in painting order."""
        self.rects = np.array([r for _, r in regions], dtype=np.float64).reshape(-1, 4)
        """Regions ``[K, 4]`` as ``(x0, y0, x1, y1)``."""
        if len(self.rects) and not ((self.rects[:, 2] > self.rects[:, 0])
                                    & (self.rects[:, 3] > self.rects[:, 1])).all():
            raise ValueError("every region needs x0 < x1 and y0 < y1")
        self.pipe_ends = np.array([[a, b] for a, b, _ in pipes], dtype=np.float64).reshape(-1, 2, 2)
        """Top lines of the pipes ``[P, 2, 2]`` (start, end)."""
        self.pipe_radius = np.array([d / 2 for _, _, d in pipes], dtype=np.float64)
        """Radius of each pipe ``[P]``."""
        self.holes = self.rects[self.codes == HOLE]
        """The hole regions ``[H, 4]``: where nothing but a pipe carries a robot."""
        self._grid = _Grid(self.rects) if len(self.rects) else None
        self._near_grids: dict[float, _Grid] = {}
        self._pipe_grids: dict[float, _Grid] = {}

    def grid_args(self) -> tuple:
        """What the code kernels take after the points: regions, their grid, the pipes and theirs."""
        return (self.codes, self.rects, *grid_arrays(self._grid), *self.pipes(),
                *grid_arrays(self.pipe_grid(0.0)))

    def pipes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The pipes' top lines' starts ``[P, 2]``, ends ``[P, 2]`` and the pipes' radii ``[P]``."""
        return (np.ascontiguousarray(self.pipe_ends[:, 0]), np.ascontiguousarray(self.pipe_ends[:, 1]),
                self.pipe_radius)

    def pipe_grid(self, reach: float) -> _Grid | None:
        """The pipes' boxes grown by their radius, ``reach`` and a hair, indexed by a grid: a
        point on a pipe's strip, or within ``reach`` of it, lies in its box (None: no pipes)."""
        if not len(self.pipe_ends):
            return None
        grid = self._pipe_grids.get(reach)
        if grid is None:
            a, b = self.pipe_ends[:, 0], self.pipe_ends[:, 1]
            grow = (self.pipe_radius[:, None] + reach) * (1 + 1e-9) + 1e-9
            grid = self._pipe_grids[reach] = _Grid(np.concatenate([np.minimum(a, b) - grow,
                                                                   np.maximum(a, b) + grow], 1))
        return grid

    def near_grid(self, reach: float):
        """The holes grown by a hair more than ``reach``, indexed by a grid (:meth:`near_hole`)."""
        grid = self._near_grids.get(reach)
        if grid is None:
            grow = reach * (1 + 1e-9) + 1e-12
            grid = self._near_grids[reach] = _Grid(self.holes + np.array([-grow, -grow, grow, grow]))
        return grid

    def ground_at(self, points: np.ndarray) -> np.ndarray:
        """Ground codes ``int8[...]`` at points ``[..., 2]``."""
        p = np.asarray(points, dtype=np.float64)
        x, y = p[..., 0], p[..., 1]
        flat = np.empty(x.size, dtype=np.int8)
        _paint_all(np.ascontiguousarray(x).reshape(-1), np.ascontiguousarray(y).reshape(-1), flat,
                   *self.grid_args())
        return flat.reshape(x.shape)

    def on_pipe(self, points: np.ndarray) -> np.ndarray:
        """Whether points ``[..., 2]`` lie on a pipe's strip: ``pipe_distance(points) <= 0``,
        through the pipes' grid (a pipe lies over every region, so it is ``ground_at``'s PIPE)."""
        return self.ground_at(points) == PIPE

    def _strip_gap(self, q: np.ndarray, pipe: np.ndarray | slice) -> np.ndarray:
        """How far points ``q[..., 2]`` lie to the side of pipes ``pipe``'s strips, each point
        against its pipe (broadcast): +inf beyond a pipe's ends."""
        a, d = self.pipe_ends[pipe, 0], (self.pipe_ends[:, 1] - self.pipe_ends[:, 0])[pipe]
        t = ((q - a) * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-18)
        r = q - (a + t[..., None] * d)
        gap = np.sqrt(r[..., 0] * r[..., 0] + r[..., 1] * r[..., 1]) - self.pipe_radius[pipe]
        gap[(t < 0.0) | (t > 1.0)] = np.inf
        return gap

    def pipe_distance(self, points: np.ndarray) -> np.ndarray:
        """How far ``[...]`` points ``[..., 2]`` lie to the side of the nearest pipe's strip,
        which ends square at the pipe's ends (≤ 0 on a pipe; +inf off every pipe's length)."""
        gap = self._strip_gap(np.asarray(points, dtype=np.float64)[..., None, :], slice(None))
        return gap.min(-1) if gap.shape[-1] else np.full(gap.shape[:-1], np.inf)

    def hole_distance(self, points: np.ndarray) -> np.ndarray:
        """Distance ``[...]`` from points ``[..., 2]`` to the nearest hole (0 inside one,
        +inf without holes)."""
        p = np.asarray(points, dtype=np.float64)[..., None, :]
        lo, hi = self.holes[:, :2], self.holes[:, 2:]
        gap = np.linalg.norm(np.maximum(np.maximum(lo - p, p - hi), 0.0), axis=-1)
        return gap.min(-1) if gap.shape[-1] else np.full(gap.shape[:-1], np.inf)

    def near_hole(self, points: np.ndarray, reach: float) -> np.ndarray:
        """``hole_distance(points) < reach``, measured only against the holes whose box grown
        by ``reach`` holds the point (the same arithmetic, so the same answer)."""
        p = np.asarray(points, dtype=np.float64)
        out = np.zeros(p.shape[:-1], dtype=bool)
        if not len(self.holes):
            return out
        grid = self.near_grid(reach)
        flat = out.reshape(-1)
        _within(np.ascontiguousarray(p[..., 0]).reshape(-1), np.ascontiguousarray(p[..., 1]).reshape(-1),
                reach, flat, self.holes, *grid.args())
        return flat.reshape(out.shape)

    def sensors(self, pos: np.ndarray, angle: np.ndarray, reach: float,
                cache: SensorCache | None = None) -> np.ndarray:
        """The four ground sensors of robots at ``pos[..., 2]`` heading ``angle[...]``:
        codes ``int8[..., 4]`` under the points ``reach`` metres from each centre to the
        front, back, left and right (``SENSOR_BEARINGS``). With a ``cache`` (kept from call to
        call, over this map) robots whose pose is unchanged keep their codes, in place: the
        same answer, read-only, and the cache's own, good until the next call with it."""
        p = np.asarray(pos, dtype=np.float64)
        a = np.asarray(angle, dtype=np.float64)
        if p.shape != (*a.shape, 2):
            raise ValueError(f"pos must be [..., 2] and angle [...], got {p.shape} and {a.shape}")
        x, y = np.ascontiguousarray(p[..., 0]).reshape(-1), np.ascontiguousarray(p[..., 1]).reshape(-1)
        a = np.ascontiguousarray(a).reshape(-1)
        known = cache is not None and cache.key == (a.size, float(reach))
        if cache is not None and not known:
            cache.key, cache.x, cache.y, cache.angle = (a.size, float(reach)), x.copy(), y.copy(), a.copy()
            cache.out = np.empty((a.size, len(SENSOR_BEARINGS)), dtype=np.int8)
        out = cache.out if cache is not None else np.empty((a.size, len(SENSOR_BEARINGS)), dtype=np.int8)
        was = (cache.x, cache.y, cache.angle) if known else (x, y, a)
        kept = _sense_all(x, y, a, float(reach), np.array(SENSOR_BEARINGS), out, known, *was,
                          *self.grid_args())
        if cache is not None:
            cache.reused += kept
            out = out.view()
            out.flags.writeable = False  # the cache's: the next call reads and rewrites it
        return out.reshape(*p.shape[:-1], len(SENSOR_BEARINGS))

    def hole_edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The holes' sides as segments: starts ``[4H, 2]``, ends ``[4H, 2]`` and outward
        unit normals ``[4H, 2]`` (bottom, right, top, left of each hole)."""
        x0, y0, x1, y1 = (self.holes[:, k] for k in range(4))
        corners = np.stack([np.stack([x0, y0], -1), np.stack([x1, y0], -1),
                            np.stack([x1, y1], -1), np.stack([x0, y1], -1)], 1)   # [H, 4, 2]
        normals = np.broadcast_to(np.array([[0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]]),
                                  corners.shape)
        return (corners.reshape(-1, 2), np.roll(corners, -1, axis=1).reshape(-1, 2),
                normals.reshape(-1, 2))

    def polygons(self) -> list[Polygon]:
        """The regions and pipes for :class:`swarmenv.sim.render.Frame` (floor is the
        background left to the caller)."""
        out = [Polygon(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]), GROUND_RGB[c],
                       outline=GROUND_RGB[c]) for c, (x0, y0, x1, y1) in zip(self.codes, self.rects,
                                                                             strict=True)]
        for (a, b), r in zip(self.pipe_ends, self.pipe_radius, strict=True):
            d = (b - a) / max(float(np.linalg.norm(b - a)), 1e-12)
            n = r * np.array([-d[1], d[0]])
            out.append(Polygon(np.array([a - n, b - n, b + n, a + n]), GROUND_RGB[PIPE]))
        return out
