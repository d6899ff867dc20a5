"""Cone-sensor geometry: closest object per robot sensor cone, object counts, and block contacts."""

from __future__ import annotations

import functools
import math

import numba
import numpy as np
from numba import prange
from numpy.typing import ArrayLike

# Bits of `sensor_mask`.
MASK_FREE_BLOCK = 1
MASK_ZONE_BLOCK = 2
MASK_ROBOT = 4
MASK_WALL = 8

# Values of the `kind` output; blocks are KIND_BLOCK_A + block_type.
KIND_NONE = 0
KIND_BLOCK_A = 1
KIND_BLOCK_B = 2
KIND_BLOCK_C = 3
KIND_ROBOT = 4
KIND_WALL = 5

# `front_side` values of `touching` (block-local frame).
SIDE_NONE = -1
SIDE_LEFT = 0
SIDE_RIGHT = 1
SIDE_UP = 2
SIDE_DOWN = 3

# A cone at least this wide is the whole plane.
FULL_CIRCLE_EPS = 1e-9

_GEOM_CIRCLE = 0
_GEOM_SQUARE = 1
_GEOM_HALFPLANE = 2


@numba.njit(cache=True, fastmath=False)
def _ray_entry(geom, px, py, dx, dy, g0, g1, g2, g3, g4):
    """Smallest t >= 0 with P + t·d in the object (P outside it, d unit), inf if none."""
    if geom == _GEOM_CIRCLE:  # centre (g0, g1), radius g2
        mx = g0 - px
        my = g1 - py
        proj = mx * dx + my * dy
        if proj <= 0.0:  # P is outside, so both roots would be negative
            return np.inf
        disc = proj * proj - (mx * mx + my * my - g2 * g2)
        if disc < 0.0:
            return np.inf
        return proj - math.sqrt(disc)
    if geom == _GEOM_SQUARE:  # centre (g0, g1), half-size g2, cos/sin of its angle g3, g4
        ox = px - g0
        oy = py - g1
        lo = (g3 * ox + g4 * oy, -g4 * ox + g3 * oy)
        ld = (g3 * dx + g4 * dy, -g4 * dx + g3 * dy)
        tmin = -np.inf
        tmax = np.inf
        for a in range(2):
            # explicit zero test: numba's default error model raises on x / 0.0
            if ld[a] == 0.0:
                if abs(lo[a]) > g2:
                    return np.inf
                continue
            t1 = (-g2 - lo[a]) / ld[a]
            t2 = (g2 - lo[a]) / ld[a]
            tmin = max(tmin, min(t1, t2))
            tmax = min(tmax, max(t1, t2))
        if tmax < tmin or tmax < 0.0:
            return np.inf
        return max(tmin, 0.0)
    # half-plane {x : n·x >= c}, n = (g0, g1), g2 = c - n·P > 0
    nd = g0 * dx + g1 * dy
    if nd <= 0.0:
        return np.inf
    return g2 / nd


@numba.njit(cache=True, fastmath=False)
def _contact(lx, ly, hx, hy, radius, hs, eps):
    """(gap, front side) of a robot at (lx, ly) heading (hx, hy), both in a block's frame."""
    ex = lx - min(max(lx, -hs), hs)
    ey = ly - min(max(ly, -hs), hs)
    gap = max(math.sqrt(ex * ex + ey * ey) - radius, 0.0)
    fx = lx + radius * hx
    fy = ly + radius * hy
    ex = fx - min(max(fx, -hs), hs)
    ey = fy - min(max(fy, -hs), hs)
    if ex * ex + ey * ey > eps * eps:
        return gap, SIDE_NONE
    # the square's half-sizes are equal, so the dominant local coordinate picks the side
    if abs(fx) >= abs(fy):
        return gap, SIDE_LEFT if fx < 0.0 else SIDE_RIGHT
    return gap, SIDE_UP if fy > 0.0 else SIDE_DOWN


# Columns of the table of objects one robot may sense (see _cone_query_kernel): floats
# g0..g4 (the shape, as _ray_entry takes it), dq, ux, uy, cdx, cdy, sin_a, cos_a (as
# _fold_objects takes them); ints geom, overlap, mask bit, kind, is_robot, is_free, need.
_N_FCOLS = 12
_N_ICOLS = 7


@numba.njit(cache=True, fastmath=False)
def _fold_objects(dist, kind, robots_seen, need_seen, free_seen, b, i, n_objects, of, oi,
                  px, py, ch, sh, radius,
                  s_range, s_col, s_mask, s_full, s_cos_half, s_sin_half, s_axis, s_left, s_right):
    """Fold the first n_objects objects of the table (of, oi) into every sensor of robot (b, i).

    Per object: `dq` is the centre-to-closest-point distance, (ux, uy) the unit direction to
    that point in the robot frame. (cdx, cdy) is the unit direction to the object's bounding
    circle, which subtends ±a (sin_a, cos_a; cos_a = −1 when the robot is inside it) and lets
    most cones reject the object cheaply. One call a robot, not one an object: a call passes
    every array as a struct, which costs more than the cheap rejections it leads to.

    The sensors come by decreasing range, so the first one out of range ends an object's scan;
    sensor s writes output column s_col[s].
    """
    for o in range(n_objects):
        g0 = of[o, 0]
        g1 = of[o, 1]
        g2 = of[o, 2]
        g3 = of[o, 3]
        g4 = of[o, 4]
        dq = of[o, 5]
        ux = of[o, 6]
        uy = of[o, 7]
        cdx = of[o, 8]
        cdy = of[o, 9]
        sin_a = of[o, 10]
        cos_a = of[o, 11]
        geom = oi[o, 0]
        overlap = oi[o, 1] != 0
        mask_bit = oi[o, 2]
        obj_kind = oi[o, 3]
        is_robot = oi[o, 4] != 0
        is_free = oi[o, 5] != 0
        need = oi[o, 6]
        counted = is_robot or is_free
        lower = max(dq - radius, 0.0)  # no point of the object is closer than this
        for s in range(s_range.shape[0]):
            rng = s_range[s]
            if lower > rng:
                break
            c = s_col[s]
            # bounding circle wholly outside the cone (|angle to axis| > half + a, half + a < π)
            if not s_full[s] and s_cos_half[s] > -cos_a:
                cos_lim = s_cos_half[s] * cos_a - s_sin_half[s] * sin_a
                if cdx * s_axis[s, 0] + cdy * s_axis[s, 1] < cos_lim:
                    continue
            visible = (s_mask[s] & mask_bit) != 0
            # Exact cone work is only worth it if the object is counted or could become closest.
            if not counted and not (visible and lower < dist[b, i, c]):
                continue
            if overlap:
                d = 0.0
            else:
                # If the object's nearest point is in the cone it is the answer. Otherwise the
                # nearest point of object∩cone lies on a boundary ray: one strictly inside the
                # cone would be a local, hence (convex object) global, minimiser over the whole
                # object. Cone convexity is never used, so this holds for reflex cones (fov > π)
                # as well. cos is monotone on [0, π], so the dot test is an exact angle test
                # for half ≤ π.
                if s_full[s] or ux * s_axis[s, 0] + uy * s_axis[s, 1] >= s_cos_half[s]:
                    t = dq
                else:
                    lx = ch * s_left[s, 0] - sh * s_left[s, 1]
                    ly = sh * s_left[s, 0] + ch * s_left[s, 1]
                    rx = ch * s_right[s, 0] - sh * s_right[s, 1]
                    ry = sh * s_right[s, 0] + ch * s_right[s, 1]
                    t = min(_ray_entry(geom, px, py, lx, ly, g0, g1, g2, g3, g4),
                            _ray_entry(geom, px, py, rx, ry, g0, g1, g2, g3, g4))
                    if t == np.inf:
                        continue
                d = max(t - radius, 0.0)
                if d > rng:
                    continue
            if is_robot:
                robots_seen[b, i, c] += 1
            if is_free:
                free_seen[b, i, c] += 1
                need_seen[b, i, c] += need
            # strict <: on ties the object scanned first (blocks, robots, walls; by index) wins
            if visible and d < dist[b, i, c]:
                dist[b, i, c] = d
                kind[b, i, c] = obj_kind


@numba.njit(cache=True, fastmath=False)
def _put(of, oi, n, g0, g1, g2, g3, g4, dq, ux, uy, cdx, cdy, sin_a, cos_a,
         geom, overlap, mask_bit, obj_kind, is_robot, is_free, need):
    """Write row n of the object table."""
    of[n, 0] = g0
    of[n, 1] = g1
    of[n, 2] = g2
    of[n, 3] = g3
    of[n, 4] = g4
    of[n, 5] = dq
    of[n, 6] = ux
    of[n, 7] = uy
    of[n, 8] = cdx
    of[n, 9] = cdy
    of[n, 10] = sin_a
    of[n, 11] = cos_a
    oi[n, 0] = geom
    oi[n, 1] = overlap
    oi[n, 2] = mask_bit
    oi[n, 3] = obj_kind
    oi[n, 4] = is_robot
    oi[n, 5] = is_free
    oi[n, 6] = need


@numba.njit(parallel=True, cache=True, fastmath=False)
def _cone_query_kernel(robot_xy, robot_angle, robot_active, radius,
                       block_xy, block_angle, block_state, block_type, block_need, block_size,
                       width, height, wall_inset,
                       s_range, s_col, s_mask, s_full, s_cos_half, s_sin_half, s_axis, s_left,
                       s_right, want_contacts, contact_eps, contact_max_gap):
    n_worlds, n_robots = robot_angle.shape
    n_blocks = block_state.shape[1]
    n_sensors = s_range.shape[0]
    nc = n_worlds if want_contacts else 0
    contact_gap = np.full((nc if contact_max_gap >= 0.0 else 0, n_robots, n_blocks), np.inf)
    front = np.full((nc, n_robots, n_blocks), SIDE_NONE, np.int8)
    dist = np.full((n_worlds, n_robots, n_sensors), np.inf)
    kind = np.zeros((n_worlds, n_robots, n_sensors), np.int8)
    robots_seen = np.zeros((n_worlds, n_robots, n_sensors), np.int32)
    need_seen = np.zeros((n_worlds, n_robots, n_sensors), np.int32)
    free_seen = np.zeros((n_worlds, n_robots, n_sensors), np.int32)
    max_range = 0.0
    mask_any = 0
    for s in range(n_sensors):
        max_range = max(max_range, s_range[s])
        mask_any |= s_mask[s]
    hs = 0.5 * block_size
    block_rho = hs * math.sqrt(2.0)
    block_reach2 = (max_range + radius + block_rho) ** 2
    # beyond this centre distance neither a gap <= max_gap nor a front contact <= eps can occur
    contact_reach2 = (radius + block_rho + max(contact_max_gap, contact_eps)) ** 2
    robot_reach2 = (max_range + 2.0 * radius) ** 2
    # walls as half-planes {x : n·x >= c} bounded by their colliding surfaces, wall_inset inside
    # the arena's edges; arrays because parfors cannot capture nested tuples
    wall_nx = np.array([-1.0, 1.0, 0.0, 0.0])
    wall_ny = np.array([0.0, 0.0, -1.0, 1.0])
    wall_c = np.array([-wall_inset, width - wall_inset, -wall_inset, height - wall_inset])
    n_objects = n_blocks + n_robots + 4

    # One world a task: its robots share the blocks' cos/sin, each computed by the first robot
    # near enough to need it, and the table of the objects each robot may sense.
    for b in prange(n_worlds):
        block_cos = np.empty(n_blocks)
        block_sin = np.empty(n_blocks)
        cs_done = np.zeros(n_blocks, np.bool_)
        of = np.empty((n_objects, _N_FCOLS))
        oi = np.empty((n_objects, _N_ICOLS), np.int64)
        for i in range(n_robots):
            if not robot_active[b, i]:
                continue
            px = robot_xy[b, i, 0]
            py = robot_xy[b, i, 1]
            ch = math.cos(robot_angle[b, i])
            sh = math.sin(robot_angle[b, i])
            n = 0

            for k in range(n_blocks):
                st = block_state[b, k]
                if st == 0:
                    continue
                is_free = st == 1
                cx = block_xy[b, k, 0]
                cy = block_xy[b, k, 1]
                ox = px - cx
                oy = py - cy
                dc2 = ox * ox + oy * oy
                near = want_contacts and dc2 <= contact_reach2
                # zone blocks feed no count, so only a sensor seeing them needs them
                seen = (is_free or (mask_any & MASK_ZONE_BLOCK) != 0) and dc2 <= block_reach2
                if not (near or seen):
                    continue
                if not cs_done[k]:
                    cs_done[k] = True
                    block_cos[k] = math.cos(block_angle[b, k])
                    block_sin[k] = math.sin(block_angle[b, k])
                cb = block_cos[k]
                sb = block_sin[k]
                if near:
                    g, side = _contact(cb * ox + sb * oy, -sb * ox + cb * oy, cb * ch + sb * sh,
                                       -sb * ch + cb * sh, radius, hs, contact_eps)
                    if contact_max_gap >= 0.0:
                        contact_gap[b, i, k] = g
                    front[b, i, k] = side
                if not seen:
                    continue
                dc = math.sqrt(dc2)
                cdx = 0.0
                cdy = 0.0
                sin_a = 0.0
                cos_a = -1.0
                if dc > block_rho:
                    cdx = -(ch * ox + sh * oy) / dc
                    cdy = -(-sh * ox + ch * oy) / dc
                    sin_a = block_rho / dc
                    cos_a = math.sqrt(1.0 - sin_a * sin_a)
                lx = cb * ox + sb * oy
                ly = -sb * ox + cb * oy
                qx = min(max(lx, -hs), hs)
                qy = min(max(ly, -hs), hs)
                vx = qx - lx
                vy = qy - ly
                dq = math.sqrt(vx * vx + vy * vy)
                overlap = dq == 0.0
                ux = 0.0
                uy = 0.0
                if not overlap:
                    # block frame -> robot frame is a rotation by (block_angle - heading)
                    cr = cb * ch + sb * sh
                    sr = sb * ch - cb * sh
                    ux = (cr * vx - sr * vy) / dq
                    uy = (sr * vx + cr * vy) / dq
                bit = MASK_FREE_BLOCK if is_free else MASK_ZONE_BLOCK
                _put(of, oi, n, cx, cy, hs, cb, sb, dq, ux, uy, cdx, cdy, sin_a, cos_a,
                     _GEOM_SQUARE, overlap, bit, KIND_BLOCK_A + block_type[b, k], False, is_free,
                     block_need[b, k])
                n += 1

            for j in range(n_robots):
                if j == i or not robot_active[b, j]:
                    continue
                cx = robot_xy[b, j, 0]
                cy = robot_xy[b, j, 1]
                mx = cx - px
                my = cy - py
                dc2 = mx * mx + my * my
                if dc2 > robot_reach2:
                    continue
                dc = math.sqrt(dc2)
                overlap = dc <= radius
                ux = 0.0
                uy = 0.0
                dq = 0.0
                sin_a = 0.0
                cos_a = -1.0
                if not overlap:
                    dq = dc - radius
                    ux = (ch * mx + sh * my) / dc
                    uy = (-sh * mx + ch * my) / dc
                    sin_a = radius / dc
                    cos_a = math.sqrt(1.0 - sin_a * sin_a)
                _put(of, oi, n, cx, cy, radius, 0.0, 0.0, dq, ux, uy, ux, uy, sin_a, cos_a,
                     _GEOM_CIRCLE, overlap, MASK_ROBOT, KIND_ROBOT, True, False, 0)
                n += 1

            if (mask_any & MASK_WALL) != 0:
                for w in range(4):
                    nx = wall_nx[w]
                    ny = wall_ny[w]
                    gap = wall_c[w] - (nx * px + ny * py)  # > 0 while the centre is inside
                    if gap - radius > max_range:
                        continue
                    ux = ch * nx + sh * ny
                    uy = -sh * nx + ch * ny
                    _put(of, oi, n, nx, ny, gap, 0.0, 0.0, max(gap, 0.0), ux, uy, 0.0, 0.0, 0.0,
                         -1.0, _GEOM_HALFPLANE, gap <= 0.0, MASK_WALL, KIND_WALL, False, False, 0)
                    n += 1

            _fold_objects(dist, kind, robots_seen, need_seen, free_seen, b, i, n, of, oi,
                          px, py, ch, sh, radius, s_range, s_col, s_mask, s_full, s_cos_half,
                          s_sin_half, s_axis, s_left, s_right)

    return dist, kind, robots_seen, need_seen, free_seen, contact_gap, front


def _as(x: ArrayLike, dtype) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=dtype)


def _check_scene(robot_xy, robot_angle, robot_active, block_xy, block_angle, block_state,
                 block_type, block_need, sensor_bearing, sensor_range, sensor_fov,
                 sensor_mask) -> None:
    if robot_angle.ndim != 2 or block_angle.ndim != 2 or sensor_bearing.ndim != 1:
        raise ValueError("robot_angle and block_angle must be [B,R] / [B,K], sensor_bearing [S]")
    n_worlds, n_robots = robot_angle.shape
    n_blocks = block_angle.shape[1]
    if robot_xy.shape != (n_worlds, n_robots, 2) or robot_active.shape != (n_worlds, n_robots):
        raise ValueError("robot_xy must be [B,R,2] and robot_active [B,R], matching robot_angle")
    if block_angle.shape[0] != n_worlds or block_xy.shape != (n_worlds, n_blocks, 2):
        raise ValueError("block_xy must be [B,K,2] and block_angle [B,K]")
    for arr in (block_state, block_type, block_need):
        if arr.shape != (n_worlds, n_blocks):
            raise ValueError("block_state, block_type, block_need must be [B,K]")
    for arr in (sensor_range, sensor_fov, sensor_mask):
        if arr.shape != sensor_bearing.shape:
            raise ValueError("sensor_bearing, sensor_range, sensor_fov, sensor_mask must be [S]")
    if np.any(sensor_fov < 0.0) or np.any(sensor_range < 0.0):
        raise ValueError("sensor_fov and sensor_range must be non-negative")


@functools.lru_cache(maxsize=64)
def _cones(bearing: bytes, rng: bytes, fov: bytes, mask: bytes) -> tuple[np.ndarray, ...]:
    """The kernel's sensor arrays (by decreasing range, with their output columns), made once
    per sensor set: a morphology's are the same every step."""
    sbear, srng, sfov = (np.frombuffer(x, np.float64) for x in (bearing, rng, fov))
    smask = np.frombuffer(mask, np.int32)
    half = 0.5 * sfov
    # Sensor directions in the robot frame, so the kernel only rotates them by the heading.
    axis = np.stack([np.cos(sbear), np.sin(sbear)], axis=1)
    left = np.stack([np.cos(sbear + half), np.sin(sbear + half)], axis=1)
    right = np.stack([np.cos(sbear - half), np.sin(sbear - half)], axis=1)
    full = sfov >= 2.0 * np.pi - FULL_CIRCLE_EPS
    # the kernel takes the sensors by decreasing range and writes sensor s to column col[s]
    col = np.argsort(-srng, kind="stable")
    out = (srng, smask, full, np.cos(np.minimum(half, np.pi)), np.sin(np.minimum(half, np.pi)),
           axis, left, right)
    out = (np.ascontiguousarray(srng[col]), col, *(np.ascontiguousarray(x[col]) for x in out[1:]))
    for x in out:
        x.flags.writeable = False
    return out


def cone_query(robot_xy: ArrayLike, robot_angle: ArrayLike, robot_active: ArrayLike,
               robot_radius: float, block_xy: ArrayLike, block_angle: ArrayLike,
               block_state: ArrayLike, block_type: ArrayLike, block_need: ArrayLike,
               block_size: float, width: float, height: float,
               sensor_bearing: ArrayLike, sensor_range: ArrayLike, sensor_fov: ArrayLike,
               sensor_mask: ArrayLike, contacts: tuple[float, float] | None = None,
               wall_inset: float = 0.0) -> tuple[np.ndarray, ...]:
    """Closest counted object per [B,R,S] cone: (dist, kind, robots_seen, need_seen, free_seen).

    dist: edge distance of the closest object the sensor's mask admits, inf if none. kind:
    KIND_* of that object (ties: blocks by index, then robots by index, then walls x=0, x=width,
    y=0, y=height; the first wins). robots_seen / free_seen / need_seen: other active robots /
    free blocks / summed block_need of free blocks in the cone within range, whatever the mask,
    without occlusion. Inactive robots are invisible and see nothing.

    The walls' surfaces lie ``wall_inset`` inside the arena's edges: pymunk walls are segments
    along the edges, reaching their radius to either side.

    With ``contacts=(eps, max_gap)`` two more outputs follow, those of :func:`touching` for the
    active robots, computed in the same pass over robot–block pairs; a negative ``max_gap``
    skips the gaps (an empty array comes back in their place).
    """
    f64 = np.float64
    args = (_as(robot_xy, f64), _as(robot_angle, f64), _as(robot_active, np.bool_),
            _as(block_xy, f64), _as(block_angle, f64), _as(block_state, np.int8),
            _as(block_type, np.int8), _as(block_need, np.int32), _as(sensor_bearing, f64),
            _as(sensor_range, f64), _as(sensor_fov, f64), _as(sensor_mask, np.int32))
    _check_scene(*args)
    (rxy, rang, ract, bxy, bang, bst, btyp, bneed, sbear, srng, sfov, smask) = args
    cones = _cones(sbear.tobytes(), srng.tobytes(), sfov.tobytes(), smask.tobytes())
    want = contacts is not None
    eps, max_gap = (float(contacts[0]), float(contacts[1])) if want else (0.0, 0.0)
    out = _cone_query_kernel(rxy, rang, ract, float(robot_radius), bxy, bang, bst, btyp, bneed,
                             float(block_size), float(width), float(height), float(wall_inset),
                             *cones, want, eps, max_gap)
    return out if want else out[:5]


# ---------------------------------------------------------------- slow reference (tests only)

def _ref_closest(shape, px, py):
    """(closest point of the shape to P, P inside the shape?) in world coordinates."""
    if shape[0] == "circle":
        _, cx, cy, rad = shape
        d = math.hypot(px - cx, py - cy)
        if d <= rad:
            return (px, py), True
        return (cx + (px - cx) * rad / d, cy + (py - cy) * rad / d), False
    if shape[0] == "halfplane":
        _, nx, ny, c = shape
        g = c - (nx * px + ny * py)
        return (px + g * nx, py + g * ny), g <= 0.0
    corners = shape[1]
    inside = True
    best, best_d = None, math.inf
    for a, e in zip(corners, corners[1:] + corners[:1], strict=True):
        ex, ey = e[0] - a[0], e[1] - a[1]
        if ex * (py - a[1]) - ey * (px - a[0]) < 0.0:
            inside = False
        u = min(max(((px - a[0]) * ex + (py - a[1]) * ey) / (ex * ex + ey * ey), 0.0), 1.0)
        q = (a[0] + u * ex, a[1] + u * ey)
        if math.hypot(q[0] - px, q[1] - py) < best_d:
            best, best_d = q, math.hypot(q[0] - px, q[1] - py)
    return ((px, py) if inside else best), inside


def _ref_ray(shape, px, py, dx, dy):
    """First t >= 0 where the ray P + t·d meets the shape (P outside), inf if never."""
    if shape[0] == "circle":
        _, cx, cy, rad = shape
        proj = (cx - px) * dx + (cy - py) * dy
        disc = proj * proj - ((cx - px) ** 2 + (cy - py) ** 2 - rad * rad)
        if disc < 0.0 or proj - math.sqrt(disc) < 0.0:
            return math.inf
        return proj - math.sqrt(disc)
    if shape[0] == "halfplane":
        _, nx, ny, c = shape
        nd = nx * dx + ny * dy
        return (c - (nx * px + ny * py)) / nd if nd > 0.0 else math.inf
    corners = shape[1]
    best = math.inf
    for a, e in zip(corners, corners[1:] + corners[:1], strict=True):
        ex, ey = e[0] - a[0], e[1] - a[1]
        den = dx * ey - dy * ex
        if den == 0.0:
            continue  # parallel edge: the adjacent edges catch any grazing contact
        wx, wy = a[0] - px, a[1] - py
        t = (wx * ey - wy * ex) / den
        u = (wx * dy - wy * dx) / den
        if t >= 0.0 and 0.0 <= u <= 1.0:
            best = min(best, t)
    return best


def _ref_cone_distance(shape, px, py, axis_angle, half, full, radius):
    """Edge distance d to the part of the shape inside the cone, inf if none of it is."""
    q, inside = _ref_closest(shape, px, py)
    if inside:
        return 0.0
    off = math.atan2(q[1] - py, q[0] - px) - axis_angle
    off = (off + math.pi) % (2.0 * math.pi) - math.pi
    if full or abs(off) <= half:
        t = math.hypot(q[0] - px, q[1] - py)
    else:
        t = min(_ref_ray(shape, px, py, math.cos(axis_angle + sgn * half),
                         math.sin(axis_angle + sgn * half)) for sgn in (1.0, -1.0))
    return max(t - radius, 0.0)


def cone_query_reference(robot_xy: ArrayLike, robot_angle: ArrayLike, robot_active: ArrayLike,
                         robot_radius: float, block_xy: ArrayLike, block_angle: ArrayLike,
                         block_state: ArrayLike, block_type: ArrayLike, block_need: ArrayLike,
                         block_size: float, width: float, height: float,
                         sensor_bearing: ArrayLike, sensor_range: ArrayLike,
                         sensor_fov: ArrayLike, sensor_mask: ArrayLike, wall_inset: float = 0.0,
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Plain-Python loop version of `cone_query` (same outputs), for tests only."""
    robot_xy, robot_angle = np.asarray(robot_xy, float), np.asarray(robot_angle, float)
    robot_active, block_xy = np.asarray(robot_active, bool), np.asarray(block_xy, float)
    n_worlds, n_robots = robot_angle.shape
    n_blocks, n_sensors = len(block_angle[0]), len(sensor_bearing)
    shape3 = (n_worlds, n_robots, n_sensors)
    dist = np.full(shape3, np.inf)
    kind = np.zeros(shape3, np.int8)
    robots_seen, need_seen, free_seen = (np.zeros(shape3, np.int32) for _ in range(3))
    hs = 0.5 * block_size
    for b in range(n_worlds):
        # (shape, kind, mask bit, is robot, is free, need, owner robot) in the kernel's scan order
        objects = []
        for k in range(n_blocks):
            if block_state[b][k] == 0:
                continue
            c, s = math.cos(block_angle[b][k]), math.sin(block_angle[b][k])
            corners = [(block_xy[b, k, 0] + c * x - s * y, block_xy[b, k, 1] + s * x + c * y)
                       for x, y in ((-hs, -hs), (hs, -hs), (hs, hs), (-hs, hs))]
            free = block_state[b][k] == 1
            objects.append((("poly", corners), 1 + int(block_type[b][k]),
                            MASK_FREE_BLOCK if free else MASK_ZONE_BLOCK,
                            False, free, int(block_need[b][k]), -1))
        for j in range(n_robots):
            if robot_active[b, j]:
                objects.append((("circle", robot_xy[b, j, 0], robot_xy[b, j, 1], robot_radius),
                                KIND_ROBOT, MASK_ROBOT, True, False, 0, j))
        for nx, ny, c in ((-1.0, 0.0, -wall_inset), (1.0, 0.0, width - wall_inset),
                          (0.0, -1.0, -wall_inset), (0.0, 1.0, height - wall_inset)):
            objects.append((("halfplane", nx, ny, c), KIND_WALL, MASK_WALL, False, False, 0, -1))
        for i in range(n_robots):
            if not robot_active[b, i]:
                continue
            px, py = robot_xy[b, i]
            for s in range(n_sensors):
                axis_angle = robot_angle[b, i] + sensor_bearing[s]
                full = sensor_fov[s] >= 2.0 * math.pi - FULL_CIRCLE_EPS
                for shape, okind, bit, is_robot, is_free, need, owner in objects:
                    if owner == i:
                        continue
                    d = _ref_cone_distance(shape, px, py, axis_angle, 0.5 * sensor_fov[s], full,
                                           robot_radius)
                    if d > sensor_range[s]:
                        continue
                    robots_seen[b, i, s] += is_robot
                    free_seen[b, i, s] += is_free
                    need_seen[b, i, s] += need if is_free else 0
                    if (sensor_mask[s] & bit) and d < dist[b, i, s]:
                        dist[b, i, s], kind[b, i, s] = d, okind
    return dist, kind, robots_seen, need_seen, free_seen


# ---------------------------------------------------------------- contacts

def touching(robot_xy: ArrayLike, robot_angle: ArrayLike, robot_radius: float,
             block_xy: ArrayLike, block_angle: ArrayLike, block_state: ArrayLike,
             block_size: float, eps: float,
             max_gap: float = math.inf) -> tuple[np.ndarray, np.ndarray]:
    """Robot–block contacts per [B,R,K]: (gap, front_side).

    gap: edge-to-edge distance robot circle to block square, 0 when overlapping, inf for absent
    blocks; pairs farther apart than ``max_gap`` may read inf (callers that only look for
    contacts pass a small ``max_gap`` and skip the far pairs). front_side: SIDE_* of the block
    (its local frame) that the robot's front point (centre + radius·heading) touches,
    SIDE_NONE if that point is farther than eps from the square; near a corner the larger
    |local coordinate| decides, ties going to left/right. Same kernel as :func:`cone_query`.
    """
    robot_xy, robot_angle = _as(robot_xy, np.float64), _as(robot_angle, np.float64)
    block_xy, block_angle = _as(block_xy, np.float64), _as(block_angle, np.float64)
    block_state = _as(block_state, np.int8)
    if robot_angle.ndim != 2 or robot_xy.shape != (*robot_angle.shape, 2):
        raise ValueError("robot_xy must be [B,R,2] and robot_angle [B,R]")
    if (block_angle.ndim != 2 or block_angle.shape[0] != robot_angle.shape[0]
            or block_xy.shape != (*block_angle.shape, 2) or block_state.shape != block_angle.shape):
        raise ValueError("block_xy must be [B,K,2], block_angle and block_state [B,K]")
    n_worlds, n_robots = robot_angle.shape
    none = np.zeros(0)
    out = _cone_query_kernel(robot_xy, robot_angle, np.ones((n_worlds, n_robots), np.bool_),
                             float(robot_radius), block_xy, block_angle, block_state,
                             np.zeros(block_state.shape, np.int8),
                             np.zeros(block_state.shape, np.int32), float(block_size), 1.0, 1.0,
                             0.0, none, np.zeros(0, np.intp), np.zeros(0, np.int32),
                             np.zeros(0, np.bool_), none, none,
                             np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)),
                             True, float(eps), float(max_gap))
    return out[5], out[6]
