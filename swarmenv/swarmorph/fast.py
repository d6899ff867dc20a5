"""The commonest interpreter steps compiled, on the terrain, for all robots at once.

On the terrain, nearly every robot-step is a robot in the middle of ``Phototaxis()`` (alone
or in an entity), ``RandomWalk()``, ``Connect()``, ``Retreat()`` (timed or not), or waiting in
``OpenConnSlot()`` / ``ReceiveRuleID()``. :func:`kernel_steps` runs those steps for all robots
at once, with the arithmetic of :mod:`swarmenv.swarmorph.on_terrain` and of the interpreter
(``_free``, ``_edge``, ``_object``, ``_entity``, ``_approach``, ...) written again as a numba kernel,
operation for operation, so the bits are the same. Random numbers come from each robot's own
stream (:func:`uniform`), which both sides draw from alike. A robot whose step would do
anything else (end its statement, set a flag, take a symbol) is left untouched and marked
for the Python interpreter, which then runs its whole step.
``tests/test_swarmorph_fast.py`` checks that runs with and without the kernel emit the same
actions, bit for bit, and that random robots in every state the kernel takes step alike.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from swarmenv._jit import NO_NRT as _NO_NRT
from swarmenv.sensing.angles import wrap
from swarmenv.sim.ground import FLOOR, HOLE, LEFT_BAR, PIPE, REFLECTIVE, RIGHT_BAR, SENSOR_BEARINGS
from swarmenv.swarmorph import state as S

__all__ = ["OP_CONNECT", "OP_OPEN_SLOT", "OP_OTHER", "OP_PHOTOTAXIS", "OP_RANDOM_WALK", "OP_RECEIVE_RULE",
           "OP_RETREAT", "OP_RETREAT_TIMED", "OP_SENT", "kernel_steps", "params", "uniform"]

(OP_OTHER, OP_PHOTOTAXIS, OP_RANDOM_WALK, OP_OPEN_SLOT, OP_RECEIVE_RULE, OP_CONNECT, OP_RETREAT,
 OP_RETREAT_TIMED, OP_SENT) = range(9)
"""What the instruction at a robot's program counter is, for the kernel (``OP_SENT``: a
``SendRuleID``, ``SendScript`` or ``Notify`` past its first step, every symbol handed to the
link, waiting for the last bits to go through)."""

RED, GREEN, BLUE = 1, 2, 3
FRONT, BACK, LEFT, RIGHT = range(4)
TRAIL = (BACK, FRONT, RIGHT, LEFT)  # the sensor opposite each
GO, EDGE, OBJECT, WAIT, ENTITY, HOLE_MODE, GIVEWAY = (
    S.MODES.index(m) for m in ("go", "edge", "object", "wait", "entity", "hole", "giveway"))
P_TURN, P_SEEK, P_MEASURE, P_BACK, P_FACE, P_AWAY, P_REST = (
    S.PHASES.index(p) for p in ("turn", "seek", "measure", "back", "face", "away", "rest"))
P_LEFT, P_RIGHT, P_CENTRE, P_OUT, P_IN = (S.PHASES.index(p) for p in ("left", "right", "centre", "out", "in"))
HOLE_FLAG = S.WAIT_FLAGS.index("hole-detected")
OBJECT_FLAG = S.WAIT_FLAGS.index("object-detected")
CUE_FLAG = (S.WAIT_FLAGS.index("left-bridge-cue-detected"),
            S.WAIT_FLAGS.index("right-bridge-cue-detected"))

# the numbers the kernel needs, in one float array
(K_DT, K_MAX_SPEED, K_WHEEL_BASE, K_CRUISE, K_EDGE_SPEED, K_EDGE_TILT, K_BAR_EXIT, K_SENSOR_REACH,
 K_PAIR_SHIFT, K_FACE_TOL, K_TURN_RATE, K_BESIDE, K_YIELD_RANGE, K_YIELD_TIME, K_BLOCKED,
 K_OBJECT_AT, K_ENTITY_LIMIT, K_JAM_TIME, K_JAM_DECAY, K_CONNECT_PATIENCE, K_WAIT, K_RADIUS, K_STAND,
 K_NEAR, K_REACH, K_TIP, K_PARENT_REACH, K_RETREAT_LIMIT, K_HOLD_PATIENCE, K_SCAN_SPEED, K_SCAN_REACH,
 K_OBJECT_APPROACH, K_OBJECT_IGNORE, K_HELPER_RANGE, K_CROWD, K_EDGE_PATIENCE, K_LEAVE_LO, K_LEAVE_HI,
 K_REST_LO, K_REST_HI) = range(40)


def params(dt: float, bot, behaviour, object_at: int, wait: float) -> np.ndarray:
    """The kernel's numbers: the env's step, the s-bot's tracks, the terrain behaviour's fields,
    where the object sensor is in an observation, the controller's wait for a slot that went."""
    p = behaviour
    # sums as ScriptController._approach and _robot_ahead compute them, in the same order
    stand, near = bot.radius + bot.grip_reach + 0.05, bot.radius + 0.05
    reach = bot.radius + bot.grip_reach + bot.grip_tolerance
    return np.array([dt, bot.max_speed, bot.wheel_base, bot.cruise_speed, p.edge_speed, p.edge_tilt,
                     p.bar_exit, p.sensor_reach, p.pair_shift, p.face_tolerance, p.turn_rate,
                     p.beside_range, p.yield_range, p.yield_time, p.blocked, object_at,
                     p.entity_limit, p.jam_time, p.jam_decay, p.connect_patience, wait, bot.radius,
                     stand, near, reach, bot.radius + bot.grip_reach, p.parent_reach, p.retreat_limit,
                     p.hold_patience, p.scan_speed, p.scan_reach, p.object_approach, p.object_ignore,
                     p.helper_range, p.crowd_range, p.edge_patience, *p.leave_distance, *p.rest_time])


_GOLDEN = np.uint64(0x9E3779B97F4A7C15)  # splitmix64's increment and mixers
_MIX1, _MIX2 = np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB)


@numba.njit(cache=True, inline="always")
def _uniform(n, lo: float, hi: float) -> float:
    """A draw in [lo, hi) from the robot's own stream: splitmix64 of its key and the number
    of draws it has taken (``n`` its int row), so robots draw alike in any order, here and in
    Python (:func:`uniform`)."""
    z = np.uint64(n[S.KEY]) + np.uint64(n[S.DRAWS] + 1) * _GOLDEN
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    z = z ^ (z >> np.uint64(31))
    n[S.DRAWS] += 1
    return lo + (hi - lo) * (float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0))


@numba.njit(cache=True)
def uniform(ints, lo: float, hi: float) -> float:
    """A draw in [lo, hi) from a robot's own stream, ``ints`` its row of the store's ints
    (advanced by one draw): the Python steps' draws on the terrain."""
    return _uniform(ints, lo, hi)


@numba.njit(cache=True, inline="always")
def _clip(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


@numba.njit(cache=True, inline="always")
def _is_drop(code: int) -> bool:
    return code == HOLE or code == PIPE


@numba.njit(cache=True, inline="always")
def _is_bar(code: int) -> bool:
    return code == LEFT_BAR or code == RIGHT_BAR


@numba.njit(cache=True, inline="always")
def _is_shiny(code: int) -> bool:
    return code == REFLECTIVE or code == LEFT_BAR or code == RIGHT_BAR


@numba.njit(cache=True, inline="always")
def _any_drop(g) -> bool:
    """A hole or a pipe under any of the four ground sensors (codes ``g[4]``)."""
    return _is_drop(g[0]) or _is_drop(g[1]) or _is_drop(g[2]) or _is_drop(g[3])


@numba.njit(cache=True, inline="always")
def _any_shiny(g) -> bool:
    """Reflective floor or a bar code under any of the four ground sensors."""
    return _is_shiny(g[0]) or _is_shiny(g[1]) or _is_shiny(g[2]) or _is_shiny(g[3])


@numba.njit(cache=True, inline="always")
def _point(cam, j: int) -> tuple[float, float]:
    """Camera entry ``j`` as a point in the robot's frame (``interpreter._lit``'s arithmetic)."""
    return cam[j, 1] * math.cos(cam[j, 2]), cam[j, 1] * math.sin(cam[j, 2])


@numba.njit(cache=True)
def lit_points(cam) -> np.ndarray:
    """The entries of ``cam[k, 4]`` (float64) that are present, in their order, as rows (x, y
    in the robot's frame, range, colour): ``OnTerrain.leds``, by the kernel's :func:`_point`."""
    m = 0
    for j in range(cam.shape[0]):
        if cam[j, 0] > 0:
            m += 1
    out = np.empty((m, 4))
    e = 0
    for j in range(cam.shape[0]):
        if cam[j, 0] > 0:
            out[e, 0], out[e, 1] = _point(cam, j)
            out[e, 2], out[e, 3] = cam[j, 1], cam[j, 3]
            e += 1
    return out


@numba.njit(cache=True, inline="always")
def _start_edge(f, n, light: float, clear: bool) -> None:
    """``OnTerrain._start_edge``: along the hole's edge toward the light's side (``clear``:
    first off the bar code it ran into)."""
    n[S.W_MODE], n[S.W_PHASE] = EDGE, P_TURN
    f[S.W_SIDE] = 1.0 if light >= 0 else -1.0
    f[S.W_GOAL], n[S.W_ARMED], f[S.W_BUMPS] = (1.0 if clear else 0.0), 0, 0.0
    if not clear:
        n[S.W_OVER_HOLE] = 1


@numba.njit(cache=True, inline="always")
def _wheels(act, speed: float, turn: float, k) -> None:
    half = turn * k[K_WHEEL_BASE] / 2
    act[0] = _clip((speed - half) / k[K_MAX_SPEED], -1.0, 1.0)
    act[1] = _clip((speed + half) / k[K_MAX_SPEED], -1.0, 1.0)


@numba.njit(cache=True, inline="always")
def _still(act) -> None:
    act[0] = 0.0
    act[1] = 0.0
    act[13] = 0.0


@numba.njit(cache=True, inline="always")
def _glide(act, speed: float, bearing: float, k) -> None:
    act[0] = act[1] = _clip(speed / k[K_MAX_SPEED], -1.0, 1.0)
    act[13] = wrap(bearing)


@numba.njit(cache=True, **_NO_NRT)
def _glide_clear(o, act, way: float, speed: float, k) -> bool:
    """``OnTerrain._glide_clear``: glide toward ``way`` unless the proximity cones that way see
    something (then stand still); True when it glides."""
    sector = round(way / (math.pi / 4)) % 8
    if max(o[6 + sector], o[6 + (sector + 1) % 8], o[6 + (sector - 1) % 8]) > k[K_BLOCKED]:
        return False
    _glide(act, speed, way, k)
    return True


@numba.njit(cache=True, inline="always")
def _lead(way: float) -> int:
    """``on_terrain._lead``: the ground sensor nearest bearing ``way``."""
    lead, least = 0, abs(wrap(way - SENSOR_BEARINGS[0]))
    for s in range(1, 4):
        gap = abs(wrap(way - SENSOR_BEARINGS[s]))
        if gap < least:
            lead, least = s, gap
    return lead


@numba.njit(cache=True, **_NO_NRT)
def _band_end(ground, g, way: float, moving: bool) -> bool:
    """``OnTerrain._band_end`` over a walk's ground memory (floor 0:4, then reflective 4:8)."""
    lead = _lead(way)
    trail = TRAIL[lead]
    done = moving and ground[4 + lead] and g[lead] == FLOOR and g[trail] == REFLECTIVE
    for s in range(4):
        ground[4 + s] = ground[4 + s] or (ground[s] and g[s] == REFLECTIVE)
    for s in range(4):
        ground[s] = ground[s] or g[s] == FLOOR
    return done


@numba.njit(cache=True, inline="always")
def _turn_to(act, error: float, k) -> bool:
    _still(act)
    if abs(error) < k[K_FACE_TOL]:
        return True
    _wheels(act, 0.0, _clip(3.0 * error, -k[K_TURN_RATE], k[K_TURN_RATE]), k)
    return False


@numba.njit(cache=True, **_NO_NRT)
def _red_ahead(cam, f, k) -> bool:
    if f[S.W_CALM] > 0:
        return False
    for j in range(cam.shape[0]):
        if (cam[j, 0] > 0 and cam[j, 3] == RED and cam[j, 1] <= k[K_YIELD_RANGE]
                and _point(cam, j)[0] > 0):
            return True
    return False


@numba.njit(cache=True, **_NO_NRT)
def _must_yield(cam, f, k) -> bool:
    for j in range(cam.shape[0]):
        if cam[j, 0] > 0 and cam[j, 3] == BLUE and cam[j, 1] <= k[K_BESIDE]:
            x, y = _point(cam, j)
            bearing = math.atan2(y, x)
            if -3 * math.pi / 4 <= bearing <= -math.pi / 4:
                return True
    return _red_ahead(cam, f, k)


@numba.njit(cache=True, **_NO_NRT)
def _paused(cam, f, k) -> bool:
    if not _red_ahead(cam, f, k):
        f[S.W_PAUSED] = 0.0
        return False
    f[S.W_PAUSED] += k[K_DT]
    if f[S.W_PAUSED] > k[K_YIELD_TIME]:
        f[S.W_CALM], f[S.W_PAUSED] = k[K_YIELD_TIME], 0.0
        return False
    return True


@numba.njit(cache=True, **_NO_NRT)
def _task(flag: int, cam, f, n, k) -> bool:
    """True (handled) when it must wait at the task first; False: it ends (Python's part)."""
    if _must_yield(cam, f, k):
        n[S.W_MODE], n[S.W_FLAG], f[S.W_WAITED] = WAIT, flag, 0.0
        return True
    return False


@numba.njit(cache=True, **_NO_NRT)
def _edge(o, g, light: float, cam, f, n, ground, act, k) -> bool:
    """``OnTerrain._edge``; False where it ends the behaviour."""
    side = f[S.W_SIDE]
    target = -side * math.pi / 2
    hole_side = RIGHT if side > 0 else LEFT
    phase = n[S.W_PHASE]
    if (phase == P_TURN or phase == P_SEEK or phase == P_MEASURE) and _paused(cam, f, k):
        return True
    if phase == P_TURN:
        if _turn_to(act, wrap(light - target), k):
            n[S.W_PHASE] = P_SEEK
        return True
    if phase == P_SEEK or phase == P_MEASURE:
        code = g[hole_side]
        if max(o[6], o[7], o[13]) > k[K_BLOCKED]:  # a wall or a robot: turn back
            if _robot_ahead(cam, k):
                f[S.W_BUMPS] += 1.0
                if f[S.W_BUMPS] >= k[K_EDGE_PATIENCE]:
                    _leave(f, n, ground, k)  # give the edge up to the others
                    return True
            # (a bar code under the sensor then is one to get off first, and measure anew)
            f[S.W_SIDE], n[S.W_PHASE], n[S.W_ARMED] = -side, P_TURN, 0
            f[S.W_GOAL] = 1.0 if _is_bar(code) else 0.0
            return True
        tilt = side * wrap(light - target)
        lag = -k[K_SENSOR_REACH] * math.sin(tilt)
        if phase == P_SEEK:
            if code == REFLECTIVE or code == FLOOR:
                if f[S.W_GOAL] > 0:
                    f[S.W_GOAL], f[S.W_SIDE], n[S.W_PHASE] = 0.0, -side, P_TURN
                    return True
                n[S.W_ARMED] = 1
            elif _is_bar(code) and not n[S.W_ARMED]:
                f[S.W_GOAL] = 1.0
            elif _is_bar(code):
                n[S.W_CODE], f[S.W_DIST], n[S.W_PHASE] = code, 0.0, P_MEASURE
                f[S.W_SEEN] = lag
                f[S.W_GOAL] = lag
        else:
            f[S.W_DIST] += k[K_EDGE_SPEED] * math.cos(tilt) * k[K_DT]
            if code == n[S.W_CODE]:
                f[S.W_GOAL] = f[S.W_DIST] + lag
            elif (code == REFLECTIVE or code == FLOOR) and f[S.W_DIST] - f[S.W_GOAL] > k[K_BAR_EXIT]:
                toward = 1.0 if n[S.W_CODE] == RIGHT_BAR else -1.0
                f[S.W_GOAL] = (f[S.W_DIST] - (f[S.W_SEEN] + f[S.W_GOAL]) / 2
                               - side * toward * k[K_PAIR_SHIFT])
                f[S.W_DIST], n[S.W_PHASE] = 0.0, P_BACK
                return True
        near = _is_drop(g[hole_side]) or _is_drop(g[FRONT])
        aim = target + (-side if near else side) * k[K_EDGE_TILT]
        speed = 0.0 if _is_drop(g[FRONT]) else k[K_EDGE_SPEED]
        _wheels(act, speed, _clip(3.0 * wrap(light - aim), -k[K_TURN_RATE], k[K_TURN_RATE]), k)
        return True
    if phase == P_BACK:
        f[S.W_DIST] += k[K_EDGE_SPEED] * k[K_DT]
        if f[S.W_DIST] >= abs(f[S.W_GOAL]):
            n[S.W_PHASE] = P_FACE
            return True
        _wheels(act, -math.copysign(k[K_EDGE_SPEED], f[S.W_GOAL]),
                _clip(3.0 * wrap(light - target), -k[K_TURN_RATE], k[K_TURN_RATE]), k)
        return True
    if phase == P_FACE:
        if _turn_to(act, light, k):
            code = n[S.W_CODE]
            if not _is_bar(code):
                return False
            return _task(CUE_FLAG[0] if code == LEFT_BAR else CUE_FLAG[1], cam, f, n, k)
        return True
    return False


@numba.njit(cache=True, **_NO_NRT)
def _robot_ahead(cam, k) -> bool:
    """``OnTerrain._robot_ahead``: a lit LED within ``crowd_range`` in front."""
    for j in range(cam.shape[0]):
        if cam[j, 0] > 0 and _point(cam, j)[0] > 0 and cam[j, 1] <= k[K_CROWD]:
            return True
    return False


@numba.njit(cache=True, **_NO_NRT)
def _leave(f, n, ground, k) -> None:
    """``OnTerrain._leave``: give way, back away (a drawn distance), then rest (a drawn time)."""
    n[S.W_MODE], n[S.W_PHASE] = GIVEWAY, P_AWAY
    f[S.W_DIST], f[S.W_JAM] = 0.0, 0.0
    f[S.W_GOAL] = _uniform(n, k[K_LEAVE_LO], k[K_LEAVE_HI])
    f[S.W_SEEN] = _uniform(n, k[K_REST_LO], k[K_REST_HI])
    ground[:] = False  # the way back in is a new approach


@numba.njit(cache=True, **_NO_NRT)
def _give_way(o, light: float, f, n, act, k) -> bool:
    """``OnTerrain._give_way``: back away from the light, then rest."""
    if n[S.W_PHASE] == P_AWAY:
        f[S.W_DIST] += k[K_CRUISE] * k[K_DT]
        if f[S.W_DIST] >= f[S.W_GOAL] or not _glide_clear(o, act, wrap(light + math.pi), k[K_CRUISE], k):
            n[S.W_PHASE] = P_REST
            f[S.W_DIST] = 0.0
        return True
    f[S.W_DIST] += k[K_DT]
    if f[S.W_DIST] >= f[S.W_SEEN]:
        n[S.W_MODE], n[S.W_PHASE] = GO, 0
    return True


@numba.njit(cache=True, **_NO_NRT)
def _free(o, g, walk: bool, cam, f, n, leds, ground, act, k) -> bool:
    """``OnTerrain._free`` up to what only Python does; False where it hands over."""
    for s in range(8):
        leds[s] = BLUE
    _still(act)
    light = math.atan2(o[5], o[4])
    band = False
    if not walk:
        band = _band_end(ground, g, 0.0, abs(light) < math.pi / 4) and not n[S.W_OVER_HOLE]
    for j in range(cam.shape[0]):
        if cam[j, 0] > 0 and cam[j, 3] == GREEN:
            return False  # conn-slot-detected: the behaviour ends
    dt = k[K_DT]
    f[S.W_IGNORE] = max(0.0, f[S.W_IGNORE] - dt)
    f[S.W_CALM] = max(0.0, f[S.W_CALM] - dt)
    f[S.SHY] = max(0.0, f[S.SHY] - dt)
    mode = n[S.W_MODE]
    if mode == WAIT:
        f[S.W_WAITED] += dt
        if f[S.W_WAITED] > k[K_YIELD_TIME]:
            return False
        return _must_yield(cam, f, k)
    if mode == HOLE_MODE:
        if _turn_to(act, light, k):
            return _task(HOLE_FLAG, cam, f, n, k)
        return True
    if mode == OBJECT:
        return _object(o, cam, f, n, act, k)
    if mode == GIVEWAY:
        return _give_way(o, light, f, n, act, k)
    if mode == EDGE:
        return _edge(o, g, light, cam, f, n, ground, act, k)
    if _paused(cam, f, k):
        return True
    return _go(o, g, walk, light, band, cam, f, n, ground, act, k)


@numba.njit(cache=True, **_NO_NRT)
def _go(o, g, walk: bool, light: float, band: bool, cam, f, n, ground, act, k) -> bool:
    """``_free`` in mode go, past the pause: objects, bar codes, holes, then wandering."""
    obj_at = int(k[K_OBJECT_AT])
    shiny = _any_shiny(g)
    if o[obj_at] > 0 and not shiny and f[S.W_IGNORE] <= 0 and f[S.SHY] <= 0:
        n[S.W_MODE], n[S.W_PHASE] = OBJECT, P_FACE  # an object ahead: behind it, facing the light
        return _object(o, cam, f, n, act, k)
    if _is_bar(g[0]) or _is_bar(g[1]) or _is_bar(g[2]) or _is_bar(g[3]):
        if walk:
            return False
        _start_edge(f, n, light, True)
        return True
    toward = _is_drop(g[FRONT]) or (_is_drop(g[LEFT]) and light > 0) or (_is_drop(g[RIGHT]) and light < 0)
    if not walk and shiny and toward:
        _start_edge(f, n, light, False)  # the bridged hole, ahead or beside
        return True
    if _is_drop(g[FRONT]):
        if walk:
            return False
        n[S.W_MODE] = HOLE_MODE
        return True
    if walk and shiny:  # keep off reflective floor, as off an obstacle
        f[S.LEG] = 0.0
        away = wrap(light + math.pi)
        lead = _lead(light)
        beyond = _is_shiny(g[TRAIL[lead]]) and not _is_shiny(g[lead])
        if (_is_shiny(g[BACK]) or beyond) and not _any_drop(g):
            # on it, or met from beyond: off it, or back across it, away from the light; robots
            # in the way: along it, to the left or the right
            for way in (away, wrap(away + math.pi / 2), wrap(away - math.pi / 2)):
                if _glide_clear(o, act, way, k[K_CRUISE], k):
                    return True
        if not f[S.W_TURN]:  # turn toward the freer side, and keep turning that way until off it
            crowd = (o[11] + o[12] + o[13]) - (o[7] + o[8] + o[9])  # right − left
            if crowd:
                f[S.W_TURN] = 1.0 if crowd > 0 else -1.0
            else:
                f[S.W_TURN] = -1.0 if _is_shiny(g[LEFT]) else 1.0
        _wheels(act, 0.0, 2.0 * f[S.W_TURN], k)
        return True
    f[S.W_TURN] = 0.0
    if band:
        return False
    if not walk:  # OnTerrain._held_up
        if max(o[6], o[7], o[13]) > 0.2:
            f[S.W_JAM] += k[K_DT]
        else:
            f[S.W_JAM] = max(0.0, f[S.W_JAM] - k[K_JAM_DECAY] * k[K_DT])
        if f[S.W_JAM] >= k[K_JAM_TIME]:
            if not _robot_ahead(cam, k):
                return False  # a wall, the arena's end, or an object it may not push: the obstacle met
            _leave(f, n, ground, k)  # a crowd: give way
            return True
    return _wander(o, g, not walk, f, n, act, k)


@numba.njit(cache=True, **_NO_NRT)
def _wander(o, g, phototaxis: bool, f, n, act, k) -> bool:
    """``ScriptController._wander``, and ``OnTerrain.steer_clear`` first."""
    if _is_drop(g[FRONT]) or _is_drop(g[LEFT]) or _is_drop(g[RIGHT]):
        f[S.LEG] = 0.0
        _still(act)
        _wheels(act, 0.0, -2.0 if _is_drop(g[LEFT]) else 2.0, k)
        return True
    ahead = max(o[6], o[7], o[13])
    if ahead > 0.2:
        side = 1.0 if o[13] + o[12] >= o[7] + o[8] else -1.0
        _wheels(act, 0.0, 2.0 * side, k)
        f[S.LEG] = 0.0
        return True
    if phototaxis:
        bearing = math.atan2(o[5], o[4])
        _wheels(act, k[K_CRUISE], _clip(2.0 * bearing, -2.0, 2.0), k)
        return True
    dt = k[K_DT]
    if f[S.TURN] != 0.0:
        step = math.copysign(dt, f[S.TURN])
        f[S.TURN] = 0.0 if abs(f[S.TURN]) <= dt else f[S.TURN] - step
        _wheels(act, 0.0, math.copysign(1.5, step), k)
        return True
    if f[S.LEG] <= 0.0:
        f[S.LEG] = _uniform(n, 2.0, 8.0)
        f[S.TURN] = _uniform(n, -2.0, 2.0)
    f[S.LEG] -= dt
    _wheels(act, k[K_CRUISE], 0.0, k)
    return True


@numba.njit(cache=True, **_NO_NRT)
def _object(o, cam, f, n, act, k) -> bool:
    """``OnTerrain._object``: face the light, scan sideways across the object, centre behind
    it, back out to where it stops being ahead, then in to the shovel's place; False where the
    object is met (the behaviour ends)."""
    ahead = o[int(k[K_OBJECT_AT])] > 0
    speed = k[K_SCAN_SPEED]
    phase = n[S.W_PHASE]
    if phase == P_FACE:
        if _turn_to(act, math.atan2(o[5], o[4]), k):
            if not ahead:
                return _give_up(f, n, k)
            n[S.W_PHASE], f[S.W_DIST] = P_LEFT, 0.0
        return True
    if f[S.W_DIST] > (2 * k[K_SCAN_REACH] if phase == P_RIGHT else k[K_SCAN_REACH]):
        return _give_up(f, n, k)
    f[S.W_DIST] += speed * k[K_DT]
    if phase == P_LEFT:  # sideways until the object is no longer ahead
        if not ahead:
            n[S.W_PHASE], f[S.W_DIST], f[S.W_SEEN] = P_RIGHT, 0.0, 0.0
        _glide(act, speed, math.pi / 2, k)
    elif phase == P_RIGHT:  # ... and the other way until it is no longer ahead again
        f[S.W_SEEN] = max(f[S.W_SEEN], 1.0 if ahead else 0.0)
        if f[S.W_SEEN] and not ahead:
            n[S.W_PHASE], f[S.W_GOAL], f[S.W_DIST] = P_CENTRE, f[S.W_DIST] / 2, 0.0
        _glide(act, speed, -math.pi / 2, k)
    elif phase == P_CENTRE:
        if f[S.W_DIST] >= f[S.W_GOAL]:
            n[S.W_PHASE], f[S.W_DIST] = P_OUT, 0.0
        _glide(act, speed, math.pi / 2, k)
    elif phase == P_OUT:  # back to where it just stops being ahead
        if not ahead:
            n[S.W_PHASE], f[S.W_DIST] = P_IN, 0.0
        _glide(act, -speed, 0.0, k)
    elif f[S.W_DIST] >= k[K_OBJECT_APPROACH]:  # in, at the shovel's place
        _still(act)
        for j in range(cam.shape[0]):  # OnTerrain._helper_in_view: a free robot to grow it with
            if cam[j, 0] > 0 and cam[j, 3] == BLUE and cam[j, 1] <= k[K_HELPER_RANGE]:
                return _task(OBJECT_FLAG, cam, f, n, k)
        return _give_up(f, n, k)  # nobody in view: search on
    else:
        _glide(act, speed, 0.0, k)
    return True


@numba.njit(cache=True, inline="always")
def _give_up(f, n, k) -> bool:
    """``OnTerrain._give_up``: back to the walk, ignoring objects for a while."""
    n[S.W_MODE], n[S.W_PHASE], f[S.W_IGNORE] = GO, 0, k[K_OBJECT_IGNORE]
    return True


@numba.njit(cache=True, **_NO_NRT)
def _parent_colour(cam, k) -> int:
    """``OnTerrain.parent_colour``: the colour of the lit LED nearest my gripper's tip, 0 if
    none is within ``parent_reach``."""
    best, colour = math.inf, 0
    for j in range(cam.shape[0]):
        if cam[j, 0] > 0:
            x, y = _point(cam, j)
            dx, dy = x - k[K_TIP], y  # the tip at (K_TIP, 0)
            d = math.sqrt(dx * dx + dy * dy)
            if d < best:
                best, colour = d, int(cam[j, 3])
    return colour if best <= k[K_PARENT_REACH] else 0


@numba.njit(cache=True, **_NO_NRT)
def _entity(o, g, grip: int, box: int, cam, f, n, leds, ground, act, k) -> bool:
    """``OnTerrain._entity``: a robot in an entity (or one that came apart over a hole) drives
    toward the light as one with it; False where it ends, or a rule id is to be read."""
    n[S.W_MODE] = ENTITY
    _still(act)
    if n[S.NOTES] > 0 or (o[grip] > 0 and box > 0):
        return False  # told the task is done, or sent new instructions
    if not n[S.W_SET_OFF]:
        if o[grip] > 0 and _parent_colour(cam, k) != BLUE:
            return True  # wait for the robot I grip to set off
        n[S.W_SET_OFF] = 1
    for s in range(8):
        leds[s] = BLUE
    f[S.W_TIME] += k[K_DT]
    light = math.atan2(o[5], o[4])
    band = _band_end(ground, g, light, True) and not n[S.W_OVER_HOLE]
    clear = not _any_drop(g)
    crossed = n[S.W_OVER_HOLE] and clear
    if o[grip + 1] <= 0 and (crossed or band):
        return False
    if f[S.W_TIME] > k[K_ENTITY_LIMIT] and clear:
        return False
    _glide(act, k[K_CRUISE], light, k)
    return True


@numba.njit(cache=True, **_NO_NRT)
def _retreat(o, g, timed: bool, f, n, act, k) -> bool:
    """``OnTerrain.retreat``: ``Retreat()`` away from the light while a sensor reads reflective
    floor, standing while the way is blocked; ``Retreat(t)`` back for ``f[ARG]`` s, turning
    while the way is blocked. False where it ends."""
    n[S.FRESH] = 0
    n[S.GRIPPER] = 0
    f[S.W_TIME] += k[K_DT]
    _still(act)
    if timed:
        if f[S.W_TIME] > f[S.ARG]:
            return False
        way = math.pi
    else:
        if f[S.W_TIME] > k[K_RETREAT_LIMIT]:
            return False
        if not _any_shiny(g):
            return False
        way = wrap(math.atan2(o[5], o[4]) + math.pi)
    if _is_drop(g[_lead(way)]):
        return False
    if not _glide_clear(o, act, way, k[K_CRUISE], k) and timed:
        _wheels(act, 0.0, 1.5, k)
    return True


@numba.njit(cache=True, **_NO_NRT)
def _start(o, box: int, grip: int, n) -> bool:
    """``ScriptController._step``'s start: notifications counted; False where a symbol arrives
    or an inbox is to be cleared (Python's lists)."""
    if o[grip + 1] <= 0:
        n[S.NOTES] = 0
    elif o[grip + 3] > 0:
        n[S.NOTES] += 1
    if o[grip] <= 0:
        return box == 0
    return not o[grip + 2] > 0


@numba.njit(cache=True, **_NO_NRT)
def _waits(o, op: int, box: int, grip: int, f, n, k) -> bool:
    """A step of ``OpenConnSlot()``, ``ReceiveRuleID()`` or a sent message (``OP_SENT``) that
    only goes on waiting, from past the step's start; False where it hands over."""
    if n[S.FRESH]:
        return False  # the first step lights the slot and counts, or queues the message: Python's
    if op == OP_SENT:
        return o[grip + 4] > 0  # symbols still on their way: it goes on; none: it ends
    if op == OP_RECEIVE_RULE:
        if box > 0 or n[S.NOTES] > 0:
            return False  # a rule id, or a notification: the wait ends
        if o[grip + 1] > 0:
            return True
        if o[grip] <= 0:
            return False  # connected to nobody: it ends
        return _holds_on(f, k)
    if o[grip + 1] > n[S.COUNT] or f[S.W_GOAL] == 0.0:
        return False  # a robot gripped the slot, or its patience is yet to be drawn
    f[S.W_TIME] += k[K_DT]  # OnTerrain.slot_lapse
    if o[grip] > 0:
        f[S.W_TIME] = 0.0
        return o[grip + 1] > 0 or _holds_on(f, k)
    return f[S.W_TIME] <= f[S.W_GOAL]


@numba.njit(cache=True, inline="always")
def _holds_on(f, k) -> bool:
    """``OnTerrain.held_too_long`` short of letting go: False where it lets go."""
    f[S.TIMER] += k[K_DT]
    return f[S.TIMER] <= k[K_HOLD_PATIENCE]


@numba.njit(cache=True, **_NO_NRT)
def _connect(o, g, cam, grip: int, f, n, leds, act, k) -> bool:
    """``Connect()`` (``ScriptController._do`` and ``_approach``) short of gripping, of giving up
    and of wandering (its draws); False where it hands over."""
    if o[grip] > 0:  # connected: the statement ends
        return False
    if n[S.FRESH]:
        n[S.FRESH] = 0
        f[S.UNSEEN] = 0.0
    elif f[S.UNSEEN] > k[K_CONNECT_PATIENCE]:
        return False
    for s in range(8):
        leds[s] = BLUE
    gx = gy = 0.0
    seen = False
    for j in range(cam.shape[0]):  # the closest green LED
        if cam[j, 0] > 0 and cam[j, 3] == GREEN:
            gx, gy = _point(cam, j)
            seen = True
            break
    if not seen:
        n[S.GRIPPER] = 0
        f[S.UNSEEN] += k[K_DT]
        return f[S.UNSEEN] <= k[K_WAIT] or _wander(o, g, False, f, n, act, k)  # past its wait
    f[S.UNSEEN] = 0.0
    if _is_drop(g[FRONT]) or _is_drop(g[LEFT]) or _is_drop(g[RIGHT]):  # OnTerrain.steer_clear
        f[S.LEG] = 0.0
        _still(act)
        _wheels(act, 0.0, -2.0 if _is_drop(g[LEFT]) else 2.0, k)
        n[S.GRIPPER], n[S.COUNT] = 0, 0
        return True
    # the slot's outward direction: away from the middle of its two nearest red ring neighbours
    d0 = d1 = math.inf
    ax = ay = bx = by = 0.0
    ring = 0
    for j in range(cam.shape[0]):
        if cam[j, 0] > 0 and cam[j, 3] == RED:
            px, py = _point(cam, j)
            dx, dy = px - gx, py - gy
            d = math.sqrt(dx * dx + dy * dy)
            if d > 0.02 and d < 0.06:
                ring += 1
                if d < d0:
                    d1, bx, by = d0, ax, ay
                    d0, ax, ay = d, px, py
                elif d < d1:
                    d1, bx, by = d, px, py
    if ring >= 2:
        ox, oy = gx - (ax + bx) / 2.0, gy - (ay + by) / 2.0
    else:
        ox, oy = -gx, -gy
    norm = max(math.sqrt(ox * ox + oy * oy), 1e-9)
    ox, oy = ox / norm, oy / norm
    sx, sy = gx + k[K_STAND] * ox, gy + k[K_STAND] * oy
    to_stand = math.sqrt(sx * sx + sy * sy)
    n[S.GRIPPER] = 0
    f[S.TIMER] += k[K_DT]
    if f[S.TIMER] > 40.0:  # this slot has not worked out for a while: it wanders
        if f[S.TIMER] > 50.0:
            f[S.TIMER] = 0.0
        return _wander(o, g, False, f, n, act, k)
    if n[S.COUNT] == 0 and to_stand > 0.02:
        best = math.inf  # another free robot (blue) nearer the slot: let it go first
        for j in range(cam.shape[0]):
            if cam[j, 0] > 0 and cam[j, 3] == BLUE:
                px, py = _point(cam, j)
                dx, dy = px - sx, py - sy
                best = min(best, math.sqrt(dx * dx + dy * dy))
        if best + k[K_RADIUS] < to_stand - 0.05:
            _wheels(act, 0.0, 0.0, k)
            return True
        ahead = False  # ScriptController._robot_ahead
        for j in range(cam.shape[0]):
            if cam[j, 0] > 0 and cam[j, 1] < k[K_NEAR] and abs(cam[j, 2]) < math.pi / 2:
                ahead = True
                break
        if o[6] > 0.75 and ahead:  # someone in the way: give way
            _wheels(act, 0.0, 2.0 * (1.0 if o[13] + o[12] >= o[7] + o[8] else -1.0), k)
            return True
        heading = math.atan2(sy, sx)
        fwd = k[K_CRUISE] if abs(heading) < 0.6 else 0.0
        _wheels(act, min(fwd, to_stand), _clip(3.0 * heading, -3.0, 3.0), k)
        return True
    n[S.COUNT] = 1  # lined up: drive in head-on
    heading = math.atan2(gy, gx)
    fwd = 0.4 * k[K_CRUISE] if abs(heading) < 0.3 else 0.0
    _wheels(act, fwd, _clip(3.0 * heading, -3.0, 3.0), k)
    dist = math.sqrt(gx * gx + gy * gy)
    n[S.GRIPPER] = 1 if dist < k[K_REACH] + 0.01 and abs(heading) < 0.25 else 0
    if dist > 0.2:
        n[S.COUNT] = 0
    return True


@numba.njit(cache=True, **_NO_NRT)
def _walk(o, g, cam, op: int, box: int, grip: int, f, n, row_leds, row_ground, act,
          k) -> bool:
    """A step of ``Phototaxis()`` (a free robot's, or an entity's) or ``RandomWalk()`` (a free
    robot's); False where it hands over."""
    connected = o[grip] > 0 or o[grip + 1] > 0
    walk = op == OP_RANDOM_WALK  # a random walk is a free robot's, connected or not (Python's)
    if n[S.FRESH]:
        n[S.FRESH] = 0
        n[S.FLAG_BITS] = 0
    if not walk:  # an entity is over a hole with any sensor above one; a free robot meets one ahead
        if connected:
            if _any_drop(g):
                n[S.W_OVER_HOLE] = 1
        elif _is_drop(g[FRONT]):
            n[S.W_OVER_HOLE] = 1
    if not walk and (connected or (n[S.W_MODE] == ENTITY and n[S.W_OVER_HOLE])):
        return _entity(o, g, grip, box, cam, f, n, row_leds, row_ground, act, k)
    if not walk and n[S.W_MODE] == ENTITY:
        n[S.W_MODE], n[S.W_SET_OFF] = GO, 0  # it came apart before any hole: on alone
    return _free(o, g, walk, cam, f, n, row_leds, row_ground, act, k)


@numba.njit(cache=True)
def kernel_steps(obs, floats, ints, leds, ground, inbox, cam_at: int, k_seen: int,
               grip: int, k, out, handled) -> None:
    """Run the step of every robot that :func:`_walk`, :func:`_connect`, :func:`_retreat` or
    :func:`_waits` handles: its state rows updated, its action in ``out[b, i]``,
    ``handled[b, i]`` True; all others untouched.

    ``inbox[b, i]`` counts the symbols its Python inbox holds. A camera entry becomes a point
    (:func:`_point`) only where a step reads it, as ``OnTerrain.leds`` computes it.
    """
    _steps(obs, floats, ints, leds, ground, inbox, cam_at, k_seen, grip, k, out, handled,
           np.empty(floats.shape[2]), np.empty(ints.shape[2], dtype=np.int64),
           np.empty(8, dtype=np.int8), np.empty(8, dtype=np.bool_), np.empty(out.shape[2]),
           np.empty(4, dtype=np.int64))


@numba.njit(cache=True, **_NO_NRT)
def _steps(obs, floats, ints, leds, ground, inbox, cam_at, k_seen, grip, k, out, handled, f, n,
           row_leds, row_ground, act, g) -> None:
    """:func:`kernel_steps` over robot after robot, in the scratch rows ``f``, ``n``,
    ``row_leds``, ``row_ground``, ``act``, ``g`` (copied in and out element by element: no
    runtime, so no reference counts on the views a robot takes)."""
    for b in range(obs.shape[0]):
        for i in range(obs.shape[1]):
            handled[b, i] = False
            op = ints[b, i, S.OP]
            if op == OP_OTHER:
                continue
            o = obs[b, i]
            for s in range(4):
                g[s] = int(np.rint(o[s]))
            cam = o[cam_at:cam_at + 4 * k_seen].reshape(k_seen, 4)
            for q in range(f.shape[0]):
                f[q] = floats[b, i, q]
            for q in range(n.shape[0]):
                n[q] = ints[b, i, q]
            for s in range(8):
                row_leds[s] = leds[b, i, s]
                row_ground[s] = ground[b, i, s]
            for q in range(act.shape[0]):
                act[q] = 0.0
            act[11] = -1.0
            act[12] = -1.0
            if not _start(o, inbox[b, i], grip, n):
                continue
            if op == OP_PHOTOTAXIS or op == OP_RANDOM_WALK:
                if not _walk(o, g, cam, op, inbox[b, i], grip, f, n, row_leds,
                             row_ground, act, k):
                    continue
            elif op == OP_RETREAT or op == OP_RETREAT_TIMED:
                if not _retreat(o, g, op == OP_RETREAT_TIMED, f, n, act, k):
                    continue
            elif op == OP_CONNECT:
                if not _connect(o, g, cam, grip, f, n, row_leds, act, k):
                    continue
            elif not _waits(o, op, inbox[b, i], grip, f, n, k):
                continue
            act[2] = 1.0 if n[S.GRIPPER] else 0.0
            for s in range(8):
                act[3 + s] = row_leds[s]
            for q in range(f.shape[0]):
                floats[b, i, q] = f[q]
            for q in range(n.shape[0]):
                ints[b, i, q] = n[q]
            for s in range(8):
                leds[b, i, s] = row_leds[s]
                ground[b, i, s] = row_ground[s]
            for q in range(act.shape[0]):
                out[b, i, q] = act[q]
            handled[b, i] = True
