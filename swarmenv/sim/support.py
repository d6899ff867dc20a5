"""Who stands and who falls: grip-graph entities, their centres of mass, and their support by floor and pipes.

Support is static balance. The ground carries a robot wherever its footprint (a disc
round its centre) lies over anything but a hole, and along the top line of a pipe where
that line crosses the footprint: a pipe is round, so it gives a line, never an area. An
entity (a robot alone, or robots gripped together, which move as one rigid body) stands
while its centre of mass lies inside the convex hull of all its members' support, at
least ``margin`` from the hull's edge; otherwise it tips over and falls. So a robot falls
once its centre crosses a hole's edge, a line of robots bridges a gap while its ends
stand on both sides of its centre of mass, a robot on one pipe (support on one line
through its centre) falls, and two robots gripped side by side, each on its own pipe,
are carried between the two lines.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np

from swarmenv.sim.ground import (
    FLOOR,
    HOLE,
    GroundMap,
    cell_of,
    grid_arrays,
    on_strip,
)
from swarmenv.sim.sbot import SBots

__all__ = ["Falls", "FootSpec", "RimCache", "StoodStill", "entity_labels", "support_depth", "unsupported"]


@dataclass(frozen=True)
class FootSpec:
    """How s-bots stand on the ground."""

    radius: float = 0.058
    """The ground carries a robot wherever it lies under this disc round the robot's centre
    (m; its tracks and chassis span the s-bot's body)."""
    margin: float = 0.005
    """An entity stands only with its centre of mass this far (m) inside its support: any
    closer to the edge and it tips over."""
    directions: int = 64
    """Directions in which the outline of an entity's support is traced; a footprint's rim
    is sampled at as many points."""
    nudge: float = 1e-6
    """How far (m) past a hole's side a point is read to tell floor from hole."""


def entity_labels(gripping: np.ndarray, alive: np.ndarray) -> np.ndarray:
    """Entities as labels ``[B, R]``: robots gripped together, directly or through others,
    share a label (unique over all worlds: the smallest flat index among them); robots
    not ``alive`` get −1. ``gripping[b, i]`` is the robot that robot ``i`` grips, −1 for none."""
    gripping = np.ascontiguousarray(gripping, dtype=np.int64)
    alive = np.ascontiguousarray(np.broadcast_to(alive, gripping.shape), dtype=np.bool_)
    out = np.empty(gripping.shape, dtype=np.int64)
    _components(gripping, alive, out)
    return out


@numba.njit(cache=True)
def _root(parent, x: int) -> int:
    while parent[x] != x:
        parent[x] = parent[parent[x]]  # path halving
        x = parent[x]
    return x


@numba.njit(cache=True)
def _components(gripping, alive, out) -> None:
    """Union-find over the grips between live robots; a set's root is always its smallest
    index, since of two roots the smaller becomes the parent."""
    b, r = gripping.shape
    parent = np.arange(b * r)
    for w in range(b):
        for i in range(r):
            j = gripping[w, i]
            if j >= 0 and alive[w, i] and alive[w, j]:
                x, y = _root(parent, w * r + i), _root(parent, w * r + j)
                if x < y:
                    parent[y] = x
                elif y < x:
                    parent[x] = y
    for w in range(b):
        for i in range(r):
            out[w, i] = _root(parent, w * r + i) if alive[w, i] else -1


@numba.njit(cache=True, fastmath=False, inline="always")
def _clip(ax, ay, bx, by, cx, cy, radius, radius2):
    """``clip_to_disc``'s arithmetic for one segment and one disc: t0, t1, whether it meets."""
    d0, d1 = bx - ax, by - ay
    f0, f1 = ax - cx, ay - cy
    dd = max(d0 * d0 + d1 * d1, 1e-18)
    half_b = (f0 * d0 + f1 * d1) / dd
    disc = half_b * half_b - ((f0 * f0 + f1 * f1) - radius2) / dd
    root = np.sqrt(max(disc, 0.0))
    t0 = min(max(-half_b - root, 0.0), 1.0)
    t1 = min(max(-half_b + root, 0.0), 1.0)
    return t0, t1, disc > 0.0 and t1 > t0


@numba.njit(cache=True, fastmath=False)
def _gather(cx, cy, reach, x0, y0, side, nx, ny, start, members, out) -> int:
    """The members, once each and in ascending order, of the grid cells that the box of
    ``reach`` round (cx, cy) meets, into ``out``; how many."""
    if nx == 0:
        return 0
    n = 0
    ix0 = min(max(math.floor((cx - reach - x0) / side), 0), nx - 1)
    ix1 = min(max(math.floor((cx + reach - x0) / side), 0), nx - 1)
    iy0 = min(max(math.floor((cy - reach - y0) / side), 0), ny - 1)
    iy1 = min(max(math.floor((cy + reach - y0) / side), 0), ny - 1)
    for iy in range(iy0, iy1 + 1):
        for ix in range(ix0, ix1 + 1):
            c = iy * nx + ix
            for m in range(start[c], start[c + 1]):
                k = members[m]
                at = n  # insertion into the sorted list, skipping one already there
                while at > 0 and out[at - 1] > k:
                    at -= 1
                if at > 0 and out[at - 1] == k:
                    continue
                for j in range(n, at, -1):
                    out[j] = out[j - 1]
                out[at] = k
                n += 1
    return n


@numba.njit(cache=True, fastmath=False)
def _stands(pts, n_pts, regs, n_regs, codes, rects, pips, n_pips, pipe_a, pipe_b, pipe_radius, out) -> int:
    """``out[j]``: whether the ground carries a robot at point ``pts[j]`` (no hole, no pipe's
    strip) for the first ``n_pts`` points, from the regions and pipes gathered round them:
    :meth:`~swarmenv.sim.ground.GroundMap.ground_at`'s arithmetic. How many it carries. (All
    points in one call: a call a point, with these arrays, cost more than the test.)"""
    n_ok = 0
    for p in range(n_pts):
        x, y = pts[p, 0], pts[p, 1]
        code = FLOOR
        for j in range(n_regs):
            k = regs[j]
            if x >= rects[k, 0] and x < rects[k, 2] and y >= rects[k, 1] and y < rects[k, 3]:
                code = codes[k]  # the last region painted over the point
        ok = code != HOLE
        if ok:
            for j in range(n_pips):
                if on_strip(x, y, pips[j], pipe_a, pipe_b, pipe_radius):
                    ok = False
                    break
        out[p] = ok
        n_ok += ok
    return n_ok


@numba.njit(cache=True, fastmath=False)
def _near_extremes(centre, u, radius, radius2, nudge, holes, hx0, hy0, hside, hnx, hny, hstart,
                   hmembers, ground, pipe_a, pipe_b, px0, py0, pside, pnx, pny, pstart, pmembers,
                   nearest_only, val, ext):
    """Each footprint's support extreme in every direction ``u[D]``, for footprints round
    ``centre[M]`` that reach a hole: the value and the point of the first best candidate in
    this order: the rim's samples over ground, then the ends of each hole's sides inside the
    footprint whose floor side carries a robot (holes in index order, sides bottom, right, top,
    left), then the ends of the pipes' top lines inside it. Only the holes and pipes whose
    grown box holds the centre (grids ``h…``, ``p…``) are clipped; the others miss the
    footprint. ``nearest_only``: the rim's samples are far enough apart, beside the rounding of
    these coordinates, that only the two nearest a direction can be its extreme."""
    n_dirs = u.shape[0]
    cand = np.empty((8 * holes.shape[0] + 2 * pipe_a.shape[0], 2))
    rim = np.empty((n_dirs, 2))
    ok = np.empty(n_dirs, dtype=np.bool_)
    ends = np.empty((8 * holes.shape[0], 2))  # where holes' sides leave the footprint
    probe = np.empty((8 * holes.shape[0], 2))  # and beside each, on the side's floor side
    carried = np.empty(8 * holes.shape[0], dtype=np.bool_)
    codes, rects, x0_, y0_, side_, nx_, ny_, start_, members_ = ground[:9]
    pipe_radius, qx0, qy0, qside, qnx, qny, qstart, qmembers = ground[11:]
    regs = np.empty(rects.shape[0], dtype=np.int64)
    pips = np.empty(pipe_a.shape[0], dtype=np.int64)
    reach = radius * (1 + 1e-6) + 2 * nudge + 1e-9  # every point read lies this near the centre
    nx = (0.0, 1.0, 0.0, -1.0)  # outward normals of a hole's bottom, right, top, left sides
    ny = (-1.0, 0.0, 1.0, 0.0)
    for m in range(centre.shape[0]):
        cx, cy = centre[m, 0], centre[m, 1]
        # the regions and pipes of the cells the footprint's box meets: every one that holds a
        # point read below, so the ground there is what ground_at reads
        n_regs = _gather(cx, cy, reach, x0_, y0_, side_, nx_, ny_, start_, members_, regs)
        n_pips = _gather(cx, cy, reach, qx0, qy0, qside, qnx, qny, qstart, qmembers, pips)
        for d in range(n_dirs):
            rim[d, 0], rim[d, 1] = cx + radius * u[d, 0], cy + radius * u[d, 1]
        n_rim = _stands(rim, n_dirs, regs, n_regs, codes, rects, pips, n_pips, pipe_a, pipe_b,
                        pipe_radius, ok)
        n_ends = 0  # the other candidates: holes' sides and pipes
        ix, iy = math.floor((cx - hx0) / hside), math.floor((cy - hy0) / hside)
        if 0 <= ix < hnx and 0 <= iy < hny:
            c = iy * hnx + ix
            for k_at in range(hstart[c], hstart[c + 1]):
                x0, y0, x1, y1 = holes[hmembers[k_at]]
                xs = (x0, x1, x1, x0, x0)
                ys = (y0, y0, y1, y1, y0)
                for e in range(4):
                    ax, ay, bx, by = xs[e], ys[e], xs[e + 1], ys[e + 1]
                    t0, t1, meets = _clip(ax, ay, bx, by, cx, cy, radius, radius2)
                    if not meets:
                        continue
                    for t in (t0, t1):
                        ex, ey = ax + t * (bx - ax), ay + t * (by - ay)
                        ends[n_ends, 0], ends[n_ends, 1] = ex, ey
                        probe[n_ends, 0], probe[n_ends, 1] = ex + nudge * nx[e], ey + nudge * ny[e]
                        n_ends += 1
        _stands(probe, n_ends, regs, n_regs, codes, rects, pips, n_pips, pipe_a, pipe_b, pipe_radius,
                carried)
        n_ok = 0
        for j in range(n_ends):  # the ends whose floor side carries a robot, in order
            if carried[j]:
                cand[n_ok, 0], cand[n_ok, 1] = ends[j, 0], ends[j, 1]
                n_ok += 1
        c = cell_of(cx, cy, px0, py0, pside, pnx, pny)
        lo, hi = (pstart[c], pstart[c + 1]) if c >= 0 else (0, 0)
        for q_at in range(lo, hi):
            q = pmembers[q_at]
            ax, ay, bx, by = pipe_a[q, 0], pipe_a[q, 1], pipe_b[q, 0], pipe_b[q, 1]
            t0, t1, meets = _clip(ax, ay, bx, by, cx, cy, radius, radius2)
            if meets:
                for t in (t0, t1):
                    cand[n_ok, 0], cand[n_ok, 1] = ax + t * (bx - ax), ay + t * (by - ay)
                    n_ok += 1
        for d in range(n_dirs):
            if n_ok == 0 and n_rim == 0:  # argmax over nothing but -inf: the first rim point
                val[m, d] = -np.inf
                ext[m, d, 0], ext[m, d, 1] = rim[0, 0], rim[0, 1]
                continue
            # Of the rim points that count, only the nearest to direction d on either side can
            # be its extreme: any farther one lies lower by at least radius·(1 − cos(2π/D)), far
            # beyond rounding. The two are taken in index order, the other candidates after them,
            # and a later one wins only when strictly higher: the first best of them all.
            best, best_x, best_y = -np.inf, 0.0, 0.0
            found = False
            if n_rim and nearest_only:
                for j in range(n_dirs // 2 + 1):
                    k0, k1 = (d - j) % n_dirs, (d + j) % n_dirs
                    if ok[k0] or ok[k1]:
                        break
                for k in (min(k0, k1), max(k0, k1)):
                    if ok[k]:
                        v = rim[k, 0] * u[d, 0] + rim[k, 1] * u[d, 1]
                        if not found or v > best:
                            best, best_x, best_y, found = v, rim[k, 0], rim[k, 1], True
            elif n_rim:
                for k in range(n_dirs):
                    if ok[k]:
                        v = rim[k, 0] * u[d, 0] + rim[k, 1] * u[d, 1]
                        if not found or v > best:
                            best, best_x, best_y, found = v, rim[k, 0], rim[k, 1], True
            for j in range(n_ok):
                v = cand[j, 0] * u[d, 0] + cand[j, 1] * u[d, 1]
                if not found or v > best:
                    best, best_x, best_y, found = v, cand[j, 0], cand[j, 1], True
            val[m, d] = best
            ext[m, d, 0], ext[m, d, 1] = best_x, best_y


@numba.njit(cache=True, fastmath=False)
def _rim_extremes(p, u, radius, ext, val):
    """A footprint's extreme points ``p + radius·u`` in every direction, and their values."""
    for i in range(p.shape[0]):
        for d in range(u.shape[0]):
            ex, ey = p[i, 0] + radius * u[d, 0], p[i, 1] + radius * u[d, 1]
            ext[i, d, 0], ext[i, d, 1] = ex, ey
            val[i, d] = ex * u[d, 0] + ey * u[d, 1]


@numba.njit(cache=True, fastmath=False)
def _hull_depths(order, starts, count, val, ext, com, depth):
    """Each entity's depth: its extreme point in every direction is its first member's (in
    index order) with the best value, and the depth is the least distance from its centre of
    mass to the lines through consecutive extreme points (−inf without two distinct points
    or with a direction it has no support in)."""
    n_dirs = val.shape[1]
    a = np.empty((n_dirs, 2))
    for e in range(starts.shape[0]):
        s0, s1 = starts[e], starts[e] + count[e]
        finite = True
        for d in range(n_dirs):
            top = val[order[s0], d]
            for q in range(s0 + 1, s1):
                top = max(top, val[order[q], d])
            finite = finite and math.isfinite(top)
            w = order[s0]
            for q in range(s0, s1):
                if val[order[q], d] == top:
                    w = order[q]
                    break
            a[d, 0], a[d, 1] = ext[w, d, 0], ext[w, d, 1]
        best, edge = np.inf, False
        for d in range(n_dirs):
            nxt = (d + 1) % n_dirs
            sx, sy = a[nxt, 0] - a[d, 0], a[nxt, 1] - a[d, 1]
            length = np.sqrt(sx * sx + sy * sy)
            if length > 1e-9:
                edge = True
                rx, ry = com[e, 0] - a[d, 0], com[e, 1] - a[d, 1]
                best = min(best, (sx * ry - sy * rx) / length)
        depth[e] = best if edge and finite else -np.inf


def _nearest_only(centre: np.ndarray, foot: FootSpec) -> bool:
    """Whether neighbouring rim samples' heights differ (radius·(1 − cos(2π/D))) by far more than
    the rounding of a height at these coordinates."""
    gap = foot.radius * (1 - math.cos(2 * math.pi / foot.directions))
    return bool(gap > 1e-9 * (1.0 + float(np.abs(centre).max(initial=0.0))))


def _centres_of_mass(p: np.ndarray, ent: np.ndarray, n_ent: int) -> tuple[np.ndarray, np.ndarray]:
    """Robots per entity ``[n_ent]`` and each entity's centre of mass ``[n_ent, 2]`` (the mean
    of its robots' centres ``p[n, 2]``, ``ent[n]`` their entities; NaN for an empty one)."""
    count = np.bincount(ent, minlength=n_ent)
    with np.errstate(invalid="ignore"):
        com = np.stack([np.bincount(ent, p[:, k], n_ent) for k in (0, 1)], -1) / count[:, None]
    return count, com


class RimCache:
    """The support extremes of footprints that reach a hole, kept per robot (flat index over
    ``[B, R]``) while its centre stays exactly where it was: they depend on nothing but the
    centre and the ground, so a robot standing still (most of a line waiting at the gap) is not
    traced again. One cache serves one ground map and one :class:`FootSpec`."""

    def __init__(self, robots: int, directions: int) -> None:
        self.valid = np.zeros(robots, dtype=bool)
        self.centre = np.zeros((robots, 2))
        self.val = np.empty((robots, directions))
        self.ext = np.empty((robots, directions, 2))
        self.nearest_only: bool | None = None
        self.traced = 0
        """Footprints traced so far (the misses)."""

    def extremes(self, rows: np.ndarray, centre: np.ndarray, nearest_only: bool,
                 trace) -> tuple[np.ndarray, np.ndarray]:
        """Values ``[m, D]`` and points ``[m, D, 2]`` for robots ``rows`` at ``centre[m, 2]``:
        cached where the centre's bits are unchanged, else ``trace(centres)``."""
        if rows.size and rows.max() >= self.valid.size:
            raise ValueError(f"robot {rows.max()} is beyond this cache of {self.valid.size} robots")
        if nearest_only != self.nearest_only:
            self.valid[:], self.nearest_only = False, nearest_only
        same = self.valid[rows] & (self.centre[rows].view(np.int64) == centre.view(np.int64)).all(1)
        miss = rows[~same]
        if len(miss):
            self.val[miss], self.ext[miss] = trace(np.ascontiguousarray(centre[~same]))
            self.centre[miss], self.valid[miss] = centre[~same], True
            self.traced += len(miss)
        return self.val[rows], self.ext[rows]


@functools.cache
def _directions(n: int) -> np.ndarray:
    """Unit vectors ``[n, 2]`` at angles 2πk/n, in which a support's outline is traced."""
    k = np.arange(n)
    u = np.ascontiguousarray(np.stack([np.cos(2 * np.pi * k / n), np.sin(2 * np.pi * k / n)], -1))
    u.flags.writeable = False
    return u


def support_depth(pos: np.ndarray, labels: np.ndarray, ground: GroundMap,
                  foot: FootSpec = FootSpec(), cache: RimCache | None = None) -> np.ndarray:
    """How far ``[B, R]`` each robot's entity has its centre of mass inside its support
    (negative outside, −inf with no support; nan for robots labelled −1).

    The support's convex hull is traced by its extreme point in each of ``directions``
    directions, and the depth is the least distance from the centre of mass to the lines
    through consecutive extreme points: the hull's sides. A robot whose footprint reaches
    no hole stands on all of it, a disc, whose extreme points are exact. ``cache`` keeps the
    traced footprints of robots that have not moved (the same answers).
    """
    flat, lab = pos.reshape(-1, 2), labels.ravel()
    idx = np.flatnonzero(lab >= 0)
    out = np.full(lab.shape, np.nan)
    if not len(idx):
        return out.reshape(labels.shape)
    p = flat[idx]
    seen = np.zeros(lab.size, dtype=bool)  # labels are flat indices: rank them without a sort
    seen[lab[idx]] = True
    ent = (np.cumsum(seen) - 1)[lab[idx]]  # np.unique's inverse: each label's rank
    n_ent = int(ent.max()) + 1
    count, com = _centres_of_mass(p, ent, n_ent)
    u = _directions(foot.directions)                                     # [D, 2]
    ext, val = np.empty((len(p), len(u), 2)), np.empty((len(p), len(u)))
    _rim_extremes(p, u, foot.radius, ext, val)                           # [n, D, 2], [n, D]
    near = ground.near_hole(p, foot.radius)
    if near.any():
        centre = np.ascontiguousarray(p[near])
        nearest_only = _nearest_only(centre, foot)

        def trace(c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            v, e = np.empty((len(c), len(u))), np.empty((len(c), len(u), 2))
            _near_extremes(c, u, foot.radius, foot.radius ** 2, foot.nudge, ground.holes,
                           *ground.near_grid(foot.radius).args(), ground.grid_args(),
                           *ground.pipes()[:2], *grid_arrays(ground.pipe_grid(foot.radius)),
                           nearest_only, v, e)
            return v, e

        val[near], ext[near] = (trace(centre) if cache is None
                                else cache.extremes(idx[near], centre, nearest_only, trace))
    order = np.argsort(ent, kind="stable")
    starts = np.concatenate(([0], np.cumsum(count)[:-1]))
    depth = np.empty(n_ent)
    _hull_depths(order, starts, count, val, ext, com, depth)
    out[idx] = depth[ent]
    return out.reshape(labels.shape)


def _on_whole_discs(p: np.ndarray, lab: np.ndarray, n_labels: int, ground: GroundMap,
                    foot: FootSpec) -> np.ndarray:
    """Which robots (centres ``p[n, 2]``, entity labels ``lab[n]`` below ``n_labels``) belong to
    an entity that stands for sure, with no hull to trace: most robots, most of the time.

    An entity none of whose footprints reaches a hole stands on their whole discs. Its centre
    of mass, the mean of its robots' centres, lies at least ``radius`` inside the hull H of
    those discs. The hull traced in D directions has its corners on H, and between two of
    them H turns by 2π/D, so it lies within (L/2)·tan(π/D) of the side joining them, L the
    side's length, at most H's diameter, 2·(the farthest centre from the centre of mass +
    radius). The centre of mass is then at least radius − (that + radius)·tan(π/D) inside the
    traced hull: past ``margin``, it stands."""
    touched = np.bincount(lab, weights=ground.near_hole(p, foot.radius), minlength=n_labels) > 0
    _, com = _centres_of_mass(p, lab, n_labels)
    off = p - com[lab]
    far = np.zeros(n_labels)
    np.maximum.at(far, lab, np.sqrt(off[:, 0] * off[:, 0] + off[:, 1] * off[:, 1]))
    depth = foot.radius - (far + foot.radius) * math.tan(math.pi / foot.directions)
    return (~touched & (depth > foot.margin + 1e-6))[lab]


class StoodStill:
    """Which entities are as they were at the last check (:meth:`steady`): none of their robots
    moved (bit for bit), none joined or left. Support depends on nothing else (the ground does
    not change), and every entity that did not stand then fell, so these stand again: nothing
    to trace. Call it at every check of one swarm, or its memory is stale."""

    def __init__(self) -> None:
        self.labels: np.ndarray | None = None
        self.bits: np.ndarray | None = None

    def steady(self, pos: np.ndarray, labels: np.ndarray) -> np.ndarray:
        """Robots ``[n]`` (centres ``pos[n, 2]``, flat entity labels ``labels[n]``, −1 for
        robots out of play) whose entity is the one that stood at the last call."""
        bits = np.ascontiguousarray(pos, dtype=np.float64).view(np.int64)
        if self.labels is None or self.labels.shape != labels.shape:
            out = np.zeros(labels.shape, dtype=bool)
        else:
            changed = (labels != self.labels) | (bits != self.bits).any(1)
            dirty = np.zeros(labels.size + 1, dtype=bool)  # label −1 marks the spare last slot
            dirty[labels[changed]] = True
            dirty[self.labels[changed]] = True  # an entity a robot left
            out = (labels >= 0) & ~dirty[labels]
        self.labels, self.bits = labels.copy(), bits.copy()
        return out


def unsupported(pos: np.ndarray, gripping: np.ndarray, alive: np.ndarray, ground: GroundMap,
                foot: FootSpec = FootSpec(), cache: RimCache | None = None,
                still: StoodStill | None = None) -> np.ndarray:
    """Which live robots ``[B, R]`` belong to an entity that does not stand (see module);
    ``cache`` as :func:`support_depth`'s; with ``still`` (kept from check to check) the
    entities as they stood at the last check are not checked again."""
    labels = entity_labels(gripping, alive).ravel()
    flat = pos.reshape(-1, 2)
    check = labels >= 0
    if still is not None:
        check &= ~still.steady(flat, labels)
    live = np.flatnonzero(check)
    whole = np.zeros(labels.size, dtype=bool)
    if len(live):
        whole[live] = _on_whole_discs(flat[live], labels[live], labels.size, ground, foot)
    labels = np.where(whole | ~check, -1, labels).reshape(alive.shape)
    depth = support_depth(pos, labels, ground, foot, cache)
    return alive & (check & ~whole).reshape(alive.shape) & ~(depth >= foot.margin)


class Falls:
    """Casualties in ``B`` worlds of s-bots over one ground map.

    :meth:`check` after each physics step drops every entity that does not stand: its
    robots' connections open, they stop colliding and driving and stay where they fell,
    and no robot grips them again (:meth:`swarmenv.sim.sbot.SBots.fall`).
    """

    def __init__(self, bots: Sequence[SBots], ground: GroundMap, foot: FootSpec = FootSpec()) -> None:
        self.bots, self.ground, self.foot = list(bots), ground, foot
        n = self.bots[0].n
        if any(b.n != n for b in self.bots):
            raise ValueError("every world needs the same number of s-bots")
        self.fallen = np.stack([b.gone for b in self.bots])
        """Robots that have fallen ``[B, R]``."""
        self.rims = RimCache(self.fallen.size, foot.directions)
        """The traced footprints of robots standing still near a hole."""
        self.still = StoodStill()
        """The entities as they stood at the last check (not checked again)."""

    def check(self, pos: np.ndarray) -> np.ndarray:
        """Drop the entities that no longer stand, given robot positions ``[B, R, 2]``;
        returns the robots that fell now ``[B, R]``."""
        gripping = np.stack([b.gripping for b in self.bots])
        down = unsupported(pos, gripping, ~self.fallen, self.ground, self.foot, self.rims, self.still)
        for w, i in np.argwhere(down):  # falls are rare events: a loop over them is cheap
            self.bots[w].fall(int(i))
        self.fallen |= down
        return down

    @property
    def casualties(self) -> np.ndarray:
        """Robots fallen so far in each world ``[B]``."""
        return self.fallen.sum(1)
