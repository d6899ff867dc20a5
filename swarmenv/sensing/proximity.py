"""The s-bot's proximity ring: exact closest-surface gaps in equal body-frame cones, read linearly."""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import prange
from numpy.typing import ArrayLike

from swarmenv._jit import NO_NRT
from swarmenv.sensing.geometry import _GEOM_CIRCLE, _GEOM_HALFPLANE, _ray_entry
from swarmenv.sensing.grid import calm, cell, grid, mark

__all__ = ["ProximityCache", "cone_proximity"]


@numba.njit(cache=True, fastmath=False, inline="always")
def _fold(out, row, entry, width, half_w, sectors, ray_x, ray_y, geom, px, py, g0, g1, g2,
          dq, bearing, radius, reach):
    """Fold one convex object into the ``sectors`` readings ``out[row]`` of a robot at (px, py).

    ``dq`` is the centre-to-closest-point distance, ``bearing`` that point's body-frame
    bearing; (ray_x, ray_y) are the world directions of the cones' boundary rays, ray s being
    sector s's clockwise edge, and ``entry`` scratch space for their hits. The closest point
    of object ∩ cone is the object's own closest point when that lies in the cone, else the
    first entry of a boundary ray (a point strictly inside the cone would be a local, hence by
    convexity global, minimiser over the object).
    """
    home = math.floor((bearing + half_w) / width) % sectors
    for s in range(sectors):
        entry[s] = _ray_entry(geom, px, py, ray_x[s], ray_y[s], g0, g1, g2, 0.0, 0.0)
    for s in range(sectors):
        t = dq if s == home else min(entry[s], entry[(s + 1) % sectors])
        value = 1.0 - max(t - radius, 0.0) / reach
        if value > out[row, s]:
            out[row, s] = value


@numba.njit(cache=True, fastmath=False, inline="always")
def _rays(ray_x, ray_y, heading, sectors, w, half_w) -> None:
    """The world directions of the cones' boundary rays, unless already computed (``ray_x[0]``
    NaN: not yet)."""
    if ray_x[0] == ray_x[0]:
        return
    for s in range(sectors):
        ray_x[s] = math.cos(heading + s * w - half_w)
        ray_y[s] = math.sin(heading + s * w - half_w)


@numba.njit(cache=True, fastmath=False, inline="always")
def _other(out, row, entry, w, half_w, sectors, ray_x, ray_y, px, py, heading, cx, cy, rc, rr,
           radius) -> None:
    """Fold a disc of radius ``rc`` at (cx, cy), read up to ``rr``, into robot ``row``'s readings."""
    mx = cx - px
    my = cy - py
    dc = math.sqrt(mx * mx + my * my)
    if dc - rc - radius > rr:
        return
    if dc <= rc:  # the centre inside it: touching all round
        out[row, :] = 1.0
        return
    _rays(ray_x, ray_y, heading, sectors, w, half_w)
    _fold(out, row, entry, w, half_w, sectors, ray_x, ray_y, _GEOM_CIRCLE, px, py, cx, cy, rc,
          dc - rc, math.atan2(my, mx) - heading, radius, rr)


@numba.njit(cache=True, fastmath=False, inline="always")
def _fold_cells(out, row, entry, w, half_w, sectors, ray_x, ray_y, px, py, heading, centres, b, skip,
                rc, rr, radius, side, nx, ny, start, members) -> None:
    """Fold in the discs (``centres[b, K, 2]``, radius ``rc``, read up to ``rr``) of world
    ``b``'s grid cells (``start[b]``, ``members[b]``) round (px, py), all but disc ``skip``."""
    ix, iy = cell(px, side, nx), cell(py, side, ny)
    for cy_ in range(max(iy - 1, 0), min(iy + 2, ny)):
        for cx_ in range(max(ix - 1, 0), min(ix + 2, nx)):
            c = cy_ * nx + cx_
            for m in range(start[b, c], start[b, c + 1]):
                j = members[b, m]
                if j != skip:
                    _other(out, row, entry, w, half_w, sectors, ray_x, ray_y, px, py, heading,
                           centres[b, j, 0], centres[b, j, 1], rc, rr, radius)


@numba.njit(cache=True, fastmath=False, inline="always")
def _robot(out, row, ray_x, ray_y, entry, xy, ang, present, radius, reach, sectors, walls, circles,
           circle_radius, circle_reach, side, nx, ny, start, members, c_side, c_nx, c_ny, c_start,
           c_members):
    """The readings ``out[row]`` of robot ``row`` (flat over worlds × robots); ``ray_x``,
    ``ray_y`` and ``entry`` (``[sectors]`` each) are room for its rays and their hits."""
    n_robots = ang.shape[1]
    b = row // n_robots
    i = row % n_robots
    if not present[b, i]:
        return
    w = 2.0 * math.pi / sectors
    half_w = 0.5 * w
    px = xy[b, i, 0]
    py = xy[b, i, 1]
    heading = ang[b, i]
    ray_x[0] = np.nan  # the rays, once something is within reach (for a robot with nothing near: never)
    n_circles = circles.shape[1]
    if nx > 0:  # the robots of the 3 × 3 cells round mine; farther ones are out of reach
        _fold_cells(out, row, entry, w, half_w, sectors, ray_x, ray_y, px, py, heading, xy, b, i,
                    radius, reach, radius, side, nx, ny, start, members)
    else:
        for j in range(n_robots):
            if j != i and present[b, j]:
                _other(out, row, entry, w, half_w, sectors, ray_x, ray_y, px, py, heading,
                       xy[b, j, 0], xy[b, j, 1], radius, reach, radius)
    if nx > 0:  # the circles of the 3 × 3 cells of their own grid round mine
        _fold_cells(out, row, entry, w, half_w, sectors, ray_x, ray_y, px, py, heading, circles, b,
                    -1, circle_radius, circle_reach, radius, c_side, c_nx, c_ny, c_start, c_members)
    else:
        for j in range(n_circles):
            _other(out, row, entry, w, half_w, sectors, ray_x, ray_y, px, py, heading,
                   circles[b, j, 0], circles[b, j, 1], circle_radius, circle_reach, radius)
    for k in range(walls.shape[0]):  # half-planes {x : n·x >= c}, rows (nx, ny, c)
        wx = walls[k, 0]
        wy = walls[k, 1]
        gap = walls[k, 2] - (wx * px + wy * py)
        if gap - radius > reach:
            continue
        if gap <= 0.0:
            out[row, :] = 1.0
            continue
        _rays(ray_x, ray_y, heading, sectors, w, half_w)
        _fold(out, row, entry, w, half_w, sectors, ray_x, ray_y, _GEOM_HALFPLANE, px, py,
              wx, wy, gap, gap, math.atan2(wy, wx) - heading, radius, reach)


@numba.njit(cache=True, fastmath=False, **NO_NRT)
def _rows(lo, hi, out, keep, xy, ang, present, radius, reach, sectors, walls, circles,
          circle_radius, circle_reach, side, nx, ny, start, members, c_side, c_nx, c_ny,
          c_start, c_members, scratch):
    """The readings of robots ``lo`` to ``hi`` (flat rows) but those kept; ``scratch[3,
    sectors]`` is room for the rays and their hits (once for them all: an allocation a robot,
    or the runtime's reference counts, cost more than its cones)."""
    ray_x, ray_y, entry = scratch[0], scratch[1], scratch[2]
    for row in range(lo, hi):
        if keep[row]:
            continue  # its last readings stay
        for s in range(sectors):
            out[row, s] = 0.0
        _robot(out, row, ray_x, ray_y, entry, xy, ang, present, radius, reach, sectors, walls, circles,
               circle_radius, circle_reach, side, nx, ny, start, members, c_side, c_nx, c_ny,
               c_start, c_members)


@numba.njit(cache=True, fastmath=False, **NO_NRT)
def _serial(out, keep, xy, ang, present, radius, reach, sectors, walls, circles,
            circle_radius, circle_reach, side, nx, ny, start, members, c_side, c_nx, c_ny,
            c_start, c_members, threads, scratch):
    # _parallel's arguments (``threads`` unused), and the scratch space: one call site serves both
    _rows(0, out.shape[0], out, keep, xy, ang, present, radius, reach, sectors, walls, circles,
          circle_radius, circle_reach, side, nx, ny, start, members, c_side, c_nx, c_ny,
          c_start, c_members, scratch)


@numba.njit(parallel=True, cache=True, fastmath=False)
def _parallel(out, keep, xy, ang, present, radius, reach, sectors, walls, circles,
              circle_radius, circle_reach, side, nx, ny, start, members, c_side, c_nx, c_ny,
              c_start, c_members, threads, scratch):
    # flat over every robot of every world, so few worlds of many robots still share the cores,
    # in a few blocks a thread (each robot's readings are its own: any split gives the same)
    rows = out.shape[0]
    blocks = min(4 * threads, rows)
    for k in prange(blocks):  # each block its own scratch space (``scratch``: the serial kernel's)
        _rows(k * rows // blocks, (k + 1) * rows // blocks, out, keep, xy, ang, present, radius,
              reach, sectors, walls, circles, circle_radius, circle_reach, side, nx, ny, start,
              members, c_side, c_nx, c_ny, c_start, c_members, np.empty((3, sectors)))


@numba.njit(cache=True, fastmath=False)
def _still_rows(xy, ang, present, circles, was_xy, was_ang, was_present, was_circles, side, nx, ny,
                c_side, c_nx, c_ny, keep) -> None:
    """Which robots keep their last readings ``keep[B·R]``: robots whose pose and presence
    are bit for bit those of the last call, with no robot (present before or now) and no
    circle that moved in the 3 × 3 cells round theirs, before or now. ``was_*`` (the last
    call's inputs) are then brought up to date."""
    n_worlds, n = present.shape
    xb, ab, cb = xy.view(np.int64), ang.view(np.int64), circles.view(np.int64)
    wxb, wab, wcb = was_xy.view(np.int64), was_ang.view(np.int64), was_circles.view(np.int64)
    moved = np.empty(n, dtype=np.bool_)
    for b in range(n_worlds):
        dirty = np.zeros(nx * ny, dtype=np.bool_)
        for i in range(n):
            moved[i] = not (xb[b, i, 0] == wxb[b, i, 0] and xb[b, i, 1] == wxb[b, i, 1]
                            and ab[b, i] == wab[b, i] and present[b, i] == was_present[b, i])
            if moved[i]:
                if present[b, i]:
                    mark(dirty, xy[b, i, 0], xy[b, i, 1], side, nx, ny)
                if was_present[b, i]:
                    mark(dirty, was_xy[b, i, 0], was_xy[b, i, 1], side, nx, ny)
        c_dirty = np.zeros(c_nx * c_ny, dtype=np.bool_)
        for j in range(circles.shape[1]):
            if not (cb[b, j, 0] == wcb[b, j, 0] and cb[b, j, 1] == wcb[b, j, 1]):
                mark(c_dirty, circles[b, j, 0], circles[b, j, 1], c_side, c_nx, c_ny)
                mark(c_dirty, was_circles[b, j, 0], was_circles[b, j, 1], c_side, c_nx, c_ny)
        for i in range(n):
            x, y = xy[b, i, 0], xy[b, i, 1]
            keep[b * n + i] = (not moved[i] and calm(dirty, cell(x, side, nx), cell(y, side, ny), nx, ny)
                               and calm(c_dirty, cell(x, c_side, c_nx), cell(y, c_side, c_ny), c_nx, c_ny))
    was_xy[:] = xy
    was_ang[:] = ang
    was_present[:] = present
    was_circles[:] = circles


class ProximityCache:
    """What :func:`cone_proximity` was last given and read, so that a robot round which nothing
    moved (its pose, and every robot and circle near it before and now, bit for bit the same)
    keeps its readings, the same answers, instead of having them computed again. A call whose
    swarm, circles, arena or sensor differ from the last one's starts it afresh. One cache
    serves one swarm (of more than a few dozen robots: smaller ones are read afresh)."""

    def __init__(self) -> None:
        self.key: tuple | None = None
        self.xy = self.angle = self.present = self.circles = self.out = None
        self.reused = 0
        """Robot readings reused so far (not computed again)."""

    def _keep(self, key: tuple, xy, angle, present, circles, grids) -> np.ndarray:
        """The robots ``[B·R]`` that keep their readings (none on a fresh start)."""
        keep = np.zeros(angle.size, dtype=np.bool_)
        if key != self.key:
            self.key = key
            self.xy, self.angle, self.present = xy.copy(), angle.copy(), present.copy()
            self.circles = circles.copy()
            return keep
        _still_rows(xy, angle, present, circles, self.xy, self.angle, self.present, self.circles,
                    *grids, keep)
        self.reused += int(keep.sum())
        return keep


_GRID_ABOVE = 32
"""Robots a world above which each robot is compared only with the robots of the grid cells
round its own (the same readings: the fold keeps each sector's maximum, in any order)."""

_PARALLEL_ROWS = 512
"""Robots (all worlds together) from which the kernel runs on numba's threads, when numba has
more than one: for fewer, starting the threads costs more than the work (and far more on a
busy machine). The serial kernel runs without numba's runtime (no reference counts: at 1000
robots 0.96 -> 0.51 ms a call, one thread)."""


def cone_proximity(pos: ArrayLike, angle: ArrayLike, radius: float, reach: float,
                   arena: float | tuple[float, float], sectors: int = 8,
                   present: ArrayLike | None = None, circles: ArrayLike | None = None,
                   circle_radius: float = 0.0, reflectivity: float = 1.0,
                   wall_inset: float = 0.0, cache: ProximityCache | None = None) -> np.ndarray:
    """Proximity readings ``[B, R, sectors]`` of disc robots (``pos [B, R, 2]``, ``angle
    [B, R]``, ``radius``) in the walled square ``[0, arena]²`` or, for ``arena = (width,
    height)``, the rectangle ``[0, width] × [0, height]``.

    Sector s is the cone of ``2π / sectors`` centred on body-frame bearing ``s · 2π /
    sectors`` (sector 0 straight ahead, counter-clockwise). Each reads ``1 − d / reach``
    (clipped to [0, 1]) for the smallest gap d from the robot's rim to any part of another
    robot, of a wall (surfaces ``wall_inset`` inside the arena's edges) or of a circle inside
    the cone: a body is seen in every sector that it overlaps. ``circles`` (``[B, K, 2]``,
    or ``[K, 2]`` for all worlds) are round objects of ``circle_radius``; ``reflectivity``
    scales the range they are read at (``1 − d / (reflectivity · reach)``), so above 1 they
    read higher than a robot at the same gap and are seen farther off. Robots not
    ``present`` (``[B, R]``, default all) are seen by nobody and read 0. With a ``cache``
    (kept from call to call) the readings of robots round which nothing moved are reused, in
    place: the answer is the same, read-only, and the cache's own, good until the next call
    with that cache (copy it to keep it).
    """
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    angle = np.ascontiguousarray(angle, dtype=np.float64)
    if angle.ndim != 2 or pos.shape != (*angle.shape, 2):
        raise ValueError(f"pos must be [B, R, 2] and angle [B, R], got {pos.shape} and {angle.shape}")
    if isinstance(sectors, bool) or not isinstance(sectors, int) or sectors < 1:
        raise ValueError(f"sectors must be a whole number, at least 1; got {sectors!r}")
    if not (reach > 0 and reflectivity > 0 and circle_radius >= 0):
        raise ValueError("reach and reflectivity must be positive, circle_radius non-negative")
    n_worlds = angle.shape[0]
    width, height = arena if isinstance(arena, tuple) else (arena, arena)
    alive = (np.ones(angle.shape, dtype=np.bool_) if present is None
             else np.ascontiguousarray(np.broadcast_to(present, angle.shape), dtype=np.bool_))
    if circles is None:
        circles = np.zeros((n_worlds, 0, 2))
    circles = np.asarray(circles, dtype=np.float64)
    if circles.ndim == 2:
        circles = circles[None]
    if circles.ndim != 3 or circles.shape[2] != 2:
        raise ValueError(f"circles must be [B, K, 2] or [K, 2], got {circles.shape}")
    circles = np.ascontiguousarray(np.broadcast_to(circles, (n_worlds, *circles.shape[1:])))
    walls = np.array([[1.0, 0.0, width - wall_inset], [0.0, 1.0, height - wall_inset],
                      [-1.0, 0.0, -wall_inset], [0.0, -1.0, -wall_inset]])
    out = np.zeros((angle.size, sectors))
    threads = numba.get_num_threads()
    kernel = _parallel if angle.size >= _PARALLEL_ROWS and threads > 1 else _serial
    side, nx, ny = 1.0, 0, 0
    if angle.shape[1] > _GRID_ABOVE:
        # a robot farther than 2·radius + reach reads nothing of another: cells that wide
        side = (2 * float(radius) + float(reach)) * (1 + 1e-9) + 1e-12
        nx, ny = math.floor(width / side) + 1, math.floor(height / side) + 1
        start, members = grid(pos, alive, side, nx, ny)
        # and a circle farther than radius + circle_radius + its reach reads nothing
        c_reach = float(radius) + float(circle_radius) + float(reflectivity) * float(reach)
        c_side = c_reach * (1 + 1e-9) + 1e-12
        c_nx, c_ny = math.floor(width / c_side) + 1, math.floor(height / c_side) + 1
        c_start, c_members = grid(circles, np.ones(circles.shape[:2], dtype=np.bool_), c_side,
                                   c_nx, c_ny)
    else:
        start = members = c_start = c_members = np.zeros((1, 1), dtype=np.int64)
        c_side, c_nx, c_ny = 1.0, 0, 0
    keep = np.zeros(angle.size, dtype=np.bool_)
    if cache is not None and nx > 0:
        key = (pos.shape, circles.shape, float(radius), float(reach), width, height, sectors,
               float(circle_radius), float(reflectivity), float(wall_inset))
        keep = cache._keep(key, pos, angle, alive, circles, (side, nx, ny, c_side, c_nx, c_ny))
        if keep.any():
            out = cache.out  # rewritten in place, but for the rows kept
    kernel(out, keep, pos, angle, alive, float(radius), float(reach), sectors, walls, circles,
           float(circle_radius), float(reflectivity) * float(reach), side, nx, ny, start, members,
           c_side, c_nx, c_ny, c_start, c_members, threads, np.empty((3, sectors)))
    if cache is not None:
        cache.out = out
        out = out.view()
        out.flags.writeable = False  # the cache's: the next call reads and rewrites it
    return out.reshape(*angle.shape, sectors)
