"""The support rule's compiled kernels: the entities to check, footprint extremes near holes, hull depths."""

from __future__ import annotations

import math

import numba
import numpy as np

from swarmenv._jit import NO_NRT
from swarmenv.sim.ground import FLOOR, HOLE, _within, cell_of, on_strip

__all__: list[str] = []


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


@numba.njit(cache=True, fastmath=False, **NO_NRT)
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


@numba.njit(cache=True, fastmath=False, **NO_NRT)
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


@numba.njit(cache=True, fastmath=False)
def _whole(xs, ys, labels, n_labels, radius, tan_step, bar, holes, hx0, hy0, hside, hnx, hny, hstart,
           hmembers, out) -> None:
    """``out[k]``: whether robot ``k`` (centre ``xs[k], ys[k]``, label ``labels[k]`` below
    ``n_labels``; all of its entity's robots given) belongs to an entity none of whose
    footprints (``radius``) reaches a hole and whose centre of mass lies far enough inside
    their discs' hull: ``radius − (farthest centre from it + radius)·tan_step > bar``
    (see :func:`swarmenv.sim.support._on_whole_discs`)."""
    m = xs.shape[0]
    near = np.zeros(m, dtype=np.bool_)
    if holes.shape[0]:
        _within(xs, ys, radius, near, holes, hx0, hy0, hside, hnx, hny, hstart, hmembers)
    touched = np.zeros(n_labels, dtype=np.bool_)
    count = np.zeros(n_labels, dtype=np.int64)
    sx, sy, far = np.zeros(n_labels), np.zeros(n_labels), np.zeros(n_labels)
    for k in range(m):  # sums in index order: np.bincount's
        e = labels[k]
        touched[e] |= near[k]
        count[e] += 1
        sx[e] += xs[k]
        sy[e] += ys[k]
    for k in range(m):
        e = labels[k]
        ox, oy = xs[k] - sx[e] / count[e], ys[k] - sy[e] / count[e]
        far[e] = max(far[e], np.sqrt(ox * ox + oy * oy))
    for k in range(m):
        e = labels[k]
        out[k] = not touched[e] and radius - (far[e] + radius) * tan_step > bar


@numba.njit(cache=True, fastmath=False)
def _screen(p, labels, known, was_labels, was_bits, radius, tan_step, bar, holes, hx0, hy0, hside,
            hnx, hny, hstart, hmembers, keep) -> None:
    """``keep[i]``: robot ``i``'s label if its entity's hull must be traced, else −1.

    Skipped: robots out of play (label −1); with ``known``, the entities as they were at the
    last call (``was_labels``, ``was_bits``: the labels and the bits of the centres ``p[n, 2]``
    then): none of their robots moved, none joined or left; and the entities that stand on
    their whole discs (:func:`_whole`). ``was_*`` become this call's."""
    n = labels.shape[0]
    bits = p.view(np.int64)
    dirty = np.zeros(n + 1, dtype=np.bool_)  # slot n: label -1
    if known:
        for i in range(n):
            if labels[i] != was_labels[i] or bits[i, 0] != was_bits[i, 0] or bits[i, 1] != was_bits[i, 1]:
                dirty[labels[i] if labels[i] >= 0 else n] = True
                dirty[was_labels[i] if was_labels[i] >= 0 else n] = True  # an entity a robot left
    rows = np.empty(n, dtype=np.int64)
    m = 0
    for i in range(n):
        keep[i] = -1
        if labels[i] >= 0 and (not known or dirty[labels[i]]):
            rows[m] = i
            m += 1
    xs, ys, lab = np.empty(m), np.empty(m), np.empty(m, dtype=np.int64)
    for k in range(m):
        xs[k], ys[k], lab[k] = p[rows[k], 0], p[rows[k], 1], labels[rows[k]]
    whole = np.empty(m, dtype=np.bool_)
    _whole(xs, ys, lab, n, radius, tan_step, bar, holes, hx0, hy0, hside, hnx, hny, hstart, hmembers,
           whole)
    for k in range(m):
        if not whole[k]:
            keep[rows[k]] = lab[k]
    for i in range(n):
        was_labels[i] = labels[i]
        was_bits[i, 0], was_bits[i, 1] = bits[i, 0], bits[i, 1]


@numba.njit(cache=True, fastmath=False)
def _depths(p, labels, u, radius, radius2, nudge, gap, holes, hgrid, ground, pipe_a, pipe_b, pgrid,
            cached, valid, centre, val, ext, state, out) -> None:
    """``out[i]``: how far robot ``i``'s entity (``labels[n]``, −1: none, NaN out) has its centre
    of mass inside its support, for centres ``p[n, 2]``.

    A footprint that reaches no hole is a disc: its extreme in direction ``u[d]`` is its
    rim's point there. The others are traced (:func:`_near_extremes`), with ``cached``, only
    where the centre's bits differ from those ``valid`` in ``centre`` (their ``val``, ``ext``
    are kept there); ``state`` is [whether the cache holds traces of nearest-only rims (−1
    unknown), footprints traced so far]. Whether only the nearest rim samples count is decided
    over all the footprints near holes: ``gap`` against the rounding at the largest coordinate.
    """
    n, n_dirs = labels.shape[0], u.shape[0]
    count = np.zeros(n, dtype=np.int64)
    sx, sy = np.zeros(n), np.zeros(n)
    for i in range(n):  # sums in index order: np.bincount's
        e = labels[i]
        out[i] = np.nan
        if e >= 0:
            count[e] += 1
            sx[e] += p[i, 0]
            sy[e] += p[i, 1]
    first = np.zeros(n + 1, dtype=np.int64)  # the robots by label, then index: a counting sort
    n_ent = 0
    for e in range(n):
        first[e + 1] = first[e] + count[e]
        n_ent += count[e] > 0
    m = first[n]
    order, fill = np.empty(m, dtype=np.int64), first[:-1].copy()
    for i in range(n):
        if labels[i] >= 0:
            order[fill[labels[i]]] = i
            fill[labels[i]] += 1
    starts, sizes = np.empty(n_ent, dtype=np.int64), np.empty(n_ent, dtype=np.int64)
    com = np.empty((n_ent, 2))
    ent = 0
    for e in range(n):
        if count[e]:
            starts[ent], sizes[ent] = first[e], count[e]
            com[ent, 0], com[ent, 1] = sx[e] / count[e], sy[e] / count[e]
            ent += 1
    xs, ys = np.empty(m), np.empty(m)
    for k in range(m):
        xs[k], ys[k] = p[order[k], 0], p[order[k], 1]
    near = np.zeros(m, dtype=np.bool_)
    if holes.shape[0]:
        _within(xs, ys, radius, near, holes, hgrid[0], hgrid[1], hgrid[2], hgrid[3], hgrid[4],
                hgrid[5], hgrid[6])
    lval, lext = np.empty((m, n_dirs)), np.empty((m, n_dirs, 2))
    top = 0.0
    n_near = 0
    for k in range(m):
        if near[k]:
            top = max(top, abs(xs[k]), abs(ys[k]))
            n_near += 1
            continue
        for d in range(n_dirs):
            ex, ey = xs[k] + radius * u[d, 0], ys[k] + radius * u[d, 1]
            lext[k, d, 0], lext[k, d, 1] = ex, ey
            lval[k, d] = ex * u[d, 0] + ey * u[d, 1]
    if n_near:
        nearest_only = gap > 1e-9 * (1.0 + top)
        if cached and state[0] != nearest_only:
            valid[:] = False
            state[0] = nearest_only
        miss = np.empty(n_near, dtype=np.int64)
        n_miss = 0
        bits, kept = p.view(np.int64), centre.view(np.int64)
        for k in range(m):
            i = order[k]
            if not near[k]:
                continue
            if cached and valid[i] and kept[i, 0] == bits[i, 0] and kept[i, 1] == bits[i, 1]:
                lval[k], lext[k] = val[i], ext[i]
            else:
                miss[n_miss] = k
                n_miss += 1
        c = np.empty((n_miss, 2))
        for j in range(n_miss):
            c[j, 0], c[j, 1] = xs[miss[j]], ys[miss[j]]
        v, x = np.empty((n_miss, n_dirs)), np.empty((n_miss, n_dirs, 2))
        _near_extremes(c, u, radius, radius2, nudge, holes, hgrid[0], hgrid[1], hgrid[2], hgrid[3],
                       hgrid[4], hgrid[5], hgrid[6], ground, pipe_a, pipe_b, pgrid[0], pgrid[1],
                       pgrid[2], pgrid[3], pgrid[4], pgrid[5], pgrid[6], nearest_only, v, x)
        for j in range(n_miss):
            k, i = miss[j], order[miss[j]]
            lval[k], lext[k] = v[j], x[j]
            if cached:
                val[i], ext[i] = v[j], x[j]
                centre[i, 0], centre[i, 1] = p[i, 0], p[i, 1]
                valid[i] = True
        state[1] += n_miss
    depth = np.empty(n_ent)
    _hull_depths(np.arange(m), starts, sizes, lval, lext, com, depth)
    for e in range(n_ent):
        for k in range(starts[e], starts[e] + sizes[e]):
            out[order[k]] = depth[e]
