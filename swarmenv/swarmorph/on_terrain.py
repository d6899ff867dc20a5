"""The SWARMORPH interpreter's behaviours on the terrain env: cues, the bridge search, entities moving as one.

:class:`~swarmenv.swarmorph.interpreter.ScriptController` hands ``Phototaxis()``,
``RandomWalk()`` and ``Retreat`` to :class:`OnTerrain` when it runs on a terrain env
(docs/self-assembly.md, "SWARMORPH-script on the terrain"). Every number these behaviours
use is a field of :class:`TerrainBehaviour`.

A *free* robot (it grips no robot and no robot grips it) doing ``Phototaxis()`` heads for
the light and ends when it meets an obstacle: a green LED in view (``conn-slot-detected``);
an object ahead, once it has placed itself behind the object facing the light
(``object-detected``); a bar code, once it has centred itself on it (``left-`` /
``right-bridge-cue-detected``); a hole ahead, off reflective floor (``hole-detected``). A
hole met on reflective floor is the bridged hole: the robot follows its edge to a bar code.
Having crossed a reflective band with no hole (floor, reflective floor, floor again under a
sensor) is the end of the reflective material: it ends with no condition set. In a crowd it
gives way: turned back by robots along the hole's edge, or held up by robots on its way, it
backs away from the light and rests before it goes on; held up by a wall, it ends.

A robot in an *entity* (gripped robots) drives its tracks toward the light whatever its
heading, so that the entity moves as one. A robot that grips another sets off once the
robot it grips shows blue (has set off); until then it waits, its tracks idle. It ends when
the obstacle is overcome and no robot grips it any more (an entity comes apart from the
robots no one grips): it has been over a hole or pipe and now none is under its sensors,
or it has reached the end of a reflective band. It also ends when its entity tells it to: a
notification from a robot gripping it, or a rule id from the robot it grips.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from swarmenv.sim.ground import FLOOR, HOLE, LEFT_BAR, PIPE, REFLECTIVE, RIGHT_BAR, SENSOR_BEARINGS
from swarmenv.swarmorph import fast
from swarmenv.swarmorph.state import WalkView

__all__ = ["OnTerrain", "TerrainBehaviour"]

RED, GREEN, BLUE = 1, 2, 3
FRONT, BACK, LEFT, RIGHT = range(4)
BARS = (LEFT_BAR, RIGHT_BAR)
DROPS = (HOLE, PIPE)  # nothing to stand on (a pipe carries only along its top line)
SHINY = (REFLECTIVE, LEFT_BAR, RIGHT_BAR)


def _table(codes: tuple[int, ...]) -> np.ndarray:
    """A lookup table over ground codes: ``table[g]`` is ``np.isin(g, codes)``, a fancy index
    instead of a sort (called for every robot every step)."""
    table = np.zeros(PIPE + 1, dtype=bool)
    table[list(codes)] = True
    return table


IS_BAR, IS_DROP, IS_SHINY = _table(BARS), _table(DROPS), _table(SHINY)
CUE_OF = {LEFT_BAR: "left-bridge-cue-detected", RIGHT_BAR: "right-bridge-cue-detected"}


@dataclass(frozen=True)
class TerrainBehaviour:
    """The numbers of the interpreter's behaviours on the terrain (docs/self-assembly.md)."""

    edge_speed: float = 0.05
    """Speed (m/s) along a hole's edge while looking for a bar code."""
    edge_tilt: float = 0.25
    """Heading tilt (rad) toward a hole whose edge it follows, or away while a sensor reads the hole."""
    bar_exit: float = 0.04
    """Measuring a bar code along a hole's edge, a robot is past it once its sensor is this far (m) off it."""
    sensor_reach: float = 0.058
    """How far the ground sensors are from a robot's centre (m): where along the edge a reading was taken."""
    pair_shift: float = 0.022
    """A robot at a bar code stops this far (m) from the code's middle toward the other pipe, so
    that it and the robot at its side straddle the two pipes: (0.175 − 0.131) / 2."""
    scan_speed: float = 0.05
    """Speed (m/s) at which a robot moves sideways or to and fro to place itself behind an object."""
    scan_reach: float = 0.5
    """A robot gives an object up after moving this far (m) in one direction without the expected reading."""
    object_approach: float = 0.08
    """Behind an object, from where it just stops being ahead, a robot drives this far (m)
    toward it: its centre then stands about 0.24 m from the object's, the shovel seed's place."""
    object_ignore: float = 10.0
    """A robot ignores objects for this long (s) after meeting one that is not toward the light."""
    face_tolerance: float = 0.03
    """A robot faces the light when the light's bearing is within this (rad)."""
    turn_rate: float = 1.5
    """Fastest turn (rad/s) when turning on the spot to a bearing."""
    beside_range: float = 0.25
    """A free robot at a task waits while a free robot's (blue) LED is this near (m) at its right:
    of robots arriving side by side only the rightmost starts the morphology."""
    yield_range: float = 0.5
    """A free robot stops while a red LED (a growing structure) is this near (m) ahead, no green in view."""
    yield_time: float = 30.0
    """The longest such wait (s); after it a robot goes on and disregards those LEDs for as long."""
    entity_limit: float = 60.0
    """An entity's ``Phototaxis()`` ends this long (s) after it set off, unless a sensor reads a hole."""
    slot_patience: float = 200.0
    """``OpenConnSlot()`` by a robot gripping none gives up once no robot has gripped it for this long (s)."""
    hold_patience: float = 300.0
    """A robot that grips another, and that no robot grips, lets go once it has waited this long
    (s) in ``OpenConnSlot()`` or ``ReceiveRuleID()``: a structure whose newest member waits for
    good (two lines of two, each waiting for robots the other holds) comes apart from its end."""
    lapse_distance: float = 0.15
    """... and it then backs away from the light this far (m), off the task it had met."""
    lapse_ignore: float = 120.0
    """A robot whose slot lapsed, or sent away before its shovel set off, ignores objects this long (s)."""
    helper_range: float = 0.5
    """A robot behind an object starts a shovel only with a free robot's (blue) LED this near (m) in view."""
    connect_patience: float = 20.0
    """``Connect()`` gives up, unconnected, once no open slot has been in view for this long (s)."""
    blocked: float = 0.3
    """A proximity reading above this in the direction of motion blocks a retreat or an edge search."""
    crowd_range: float = 0.3
    """A lit LED this near (m), in front, makes what blocks an edge search a robot."""
    edge_patience: float = 2.0
    """After turning back this often for robots ahead, a robot gives the edge up to the others:
    it gives way (backs away from the light, rests, and comes back; a crowd would jam the edge)."""
    jam_time: float = 15.0
    """A free robot in phototaxis held up this long (s) gives way if robots hold it up, or
    else (a wall: the arena's end) ends its phototaxis, the obstacle met."""
    jam_decay: float = 0.5
    """Seconds of that hold-up forgotten for each second free."""
    hole_turn: tuple[float, float] = (1.4, 2.8)
    """A random walk that meets a hole turns this long (s, at 1.5 rad/s) before its next leg,
    drawn uniformly between these: 120° to 240°, away from it."""
    leave_distance: tuple[float, float] = (0.3, 1.0)
    """How far (m) a robot giving way backs away, drawn uniformly between these."""
    rest_time: tuple[float, float] = (0.0, 40.0)
    """How long (s) it then rests before phototaxis again, drawn uniformly between these."""
    retreat_limit: float = 20.0
    """``Retreat()`` gives up after this long (s)."""
    parent_reach: float = 0.035
    """The lit LED nearest the gripper tip, within this distance (m), is the gripped robot's."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in _RANGES:
                if not (isinstance(value, tuple) and len(value) == 2 and all(
                        isinstance(v, (int, float)) and math.isfinite(v) for v in value)
                        and 0 <= value[0] <= value[1]):
                    raise ValueError(f"TerrainBehaviour.{f.name} must be a pair (low, high) of "
                                     f"numbers, 0 <= low <= high; got {value!r}")
            elif not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"TerrainBehaviour.{f.name} must be a non-negative number, got {value!r}")


_RANGES = ("hole_turn", "leave_distance", "rest_time")


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _lead(way: float) -> int:
    """The ground sensor nearest bearing ``way`` (the first of two as near)."""
    return int(np.argmin(np.abs([_wrap(way - a) for a in SENSOR_BEARINGS])))


class OnTerrain:
    """The terrain behaviours of one :class:`ScriptController` (``ctl``): see the module docstring."""

    def __init__(self, ctl, behaviour: TerrainBehaviour) -> None:
        self.ctl, self.p = ctl, behaviour
        cfg = ctl.config
        self.dt, self.bot = cfg.dt, cfg.bot
        k = cfg.camera_seen
        self.grip = 14 + 4 * k
        self.obj = 19 + 4 * k

    # ------------------------------------------------------------ readings
    @staticmethod
    def ground(o: np.ndarray) -> np.ndarray:
        return np.rint(o[0:4]).astype(np.int64)

    @staticmethod
    def light(o: np.ndarray) -> float:
        return math.atan2(float(o[5]), float(o[4]))

    def leds(self, o: np.ndarray) -> np.ndarray:
        """Lit LEDs in view ``[m, 4]``: x, y (robot frame), range, colour."""
        # the compiled steps' own arithmetic (numpy's cos and sin may round otherwise)
        return fast.lit_points(np.ascontiguousarray(o[self.ctl._cam].reshape(-1, 4), dtype=np.float64))

    def parent_colour(self, o: np.ndarray) -> int:
        """The colour of the gripped robot's LED nearest my gripper tip (0 if none is near)."""
        lit = self.leds(o)
        tip = np.array([self.bot.radius + self.bot.grip_reach, 0.0])
        if not len(lit):
            return 0
        d = np.linalg.norm(lit[:, :2] - tip, axis=1)
        k = int(np.argmin(d))
        return int(lit[k, 3]) if d[k] <= self.p.parent_reach else 0

    def must_yield(self, o: np.ndarray, w: WalkView) -> bool:
        """A free robot's reason to wait at a task: a free robot close at its right, or a
        structure growing close ahead."""
        lit = self.leds(o)
        bearing = np.array([math.atan2(y, x) for x, y in lit[:, :2]]).reshape(-1)
        right = (lit[:, 3] == BLUE) & (lit[:, 2] <= self.p.beside_range) & \
            (bearing <= -math.pi / 4) & (bearing >= -3 * math.pi / 4)
        return bool(right.any()) or self._red_ahead(lit, w)

    def _red_ahead(self, lit: np.ndarray, w: WalkView) -> bool:
        if w.calm > 0:
            return False
        red = (lit[:, 3] == RED) & (lit[:, 2] <= self.p.yield_range) & (lit[:, 0] > 0)
        return bool(red.any())

    def hold(self, cond: str, o: np.ndarray) -> bool:
        """Whether the ground or the object sensor shows ``cond`` now."""
        g = self.ground(o)
        if cond == "hole-detected":  # ahead: a hole behind or beside is no hole met
            return bool(g[FRONT] == HOLE)
        if cond == "object-detected":
            return self._object_ahead(o, g)
        if cond == "left-bridge-cue-detected":
            return bool((g == LEFT_BAR).any())
        if cond == "right-bridge-cue-detected":
            return bool((g == RIGHT_BAR).any())
        return False

    def _object_ahead(self, o: np.ndarray, g: np.ndarray) -> bool:
        """An object ahead, met off reflective floor: one on or past the band has been pushed."""
        return bool(o[self.obj] > 0) and not IS_SHINY[g].any()

    # ------------------------------------------------------------ motion
    def _still(self, action: np.ndarray) -> None:
        action[0:2] = 0.0
        action[13] = 0.0

    def _glide(self, action: np.ndarray, speed: float, bearing: float) -> None:
        """Tracks turned to ``bearing`` (robot frame), both at ``speed`` m/s (negative: backward)."""
        action[0:2] = float(np.clip(speed / self.bot.max_speed, -1, 1))
        action[13] = _wrap(bearing)

    def _turn_to(self, action: np.ndarray, error: float) -> bool:
        """Turn on the spot to bring ``error`` (rad) to 0; True once within the tolerance."""
        self._still(action)
        if abs(error) < self.p.face_tolerance:
            return True
        self.ctl._wheels(action, 0.0, float(np.clip(3.0 * error, -self.p.turn_rate, self.p.turn_rate)))
        return False

    def steer_clear(self, robot, o: np.ndarray, action: np.ndarray) -> bool:
        """Turn on the spot, away from it, while a hole or pipe is ahead or beside (True then)."""
        g = self.ground(o)
        if not IS_DROP[g[[FRONT, LEFT, RIGHT]]].any():
            return False
        robot.leg = 0.0
        self._still(action)
        self.ctl._wheels(action, 0.0, -2.0 if g[LEFT] in DROPS else 2.0)
        return True

    # ------------------------------------------------------------ behaviours
    def phototaxis(self, robot, o: np.ndarray, action: np.ndarray) -> bool | None:
        w: WalkView = robot.ts
        g = self.ground(o)
        connected = o[self.grip] > 0 or o[self.grip + 1] > 0
        # an entity is over a hole with any sensor above one; a free robot meets one ahead
        w.over_hole |= bool(IS_DROP[g if connected else g[FRONT]].any())
        if connected or (w.mode == "entity" and w.over_hole):
            return self._entity(robot, w, o, g, action, connected)
        if w.mode == "entity":
            w.mode, w.set_off = "go", False  # the entity came apart before any hole: on alone
        return self._free(robot, w, o, g, action, walk=False)

    def random_walk(self, robot, o: np.ndarray, action: np.ndarray) -> bool | None:
        w: WalkView = robot.ts
        return self._free(robot, w, o, self.ground(o), action, walk=True)

    def _entity(self, robot, w: WalkView, o, g, action, connected: bool) -> bool | None:
        w.mode = "entity"
        self._still(action)
        if robot.notes > 0:  # a robot gripping me says the task is done
            robot.notes -= 1
            return False
        if o[self.grip] > 0 and robot.inbox:  # the robot I grip sends new instructions
            robot.rule_id = robot.inbox.pop(0)
            if not w.set_off:  # sent away before the entity set off: it did not grow
                robot.shy = self.p.lapse_ignore
            return False
        if not w.set_off:
            if o[self.grip] > 0 and self.parent_colour(o) != BLUE:
                return None  # wait for the robot I grip to set off
            w.set_off = True
        robot.leds[:] = BLUE
        w.time += self.dt
        band = self._band_end(w, g, self.light(o)) and not w.over_hole
        clear = not IS_DROP[g].any()
        crossed = w.over_hole and clear
        if o[self.grip + 1] <= 0 and (crossed or band):
            return False
        if w.time > self.p.entity_limit and clear:
            return False  # overdue, and not over a hole: stop here
        self._glide(action, self.bot.cruise_speed, self.light(o))
        return None

    def _band_end(self, w: WalkView, g: np.ndarray, way: float = 0.0, moving: bool = True) -> bool:
        """True once the sensor leading in the direction of motion (bearing ``way``) has come from
        floor onto reflective floor and now leaves it onto floor, the opposite sensor still on
        it, while the robot moves that way (``moving``; not while it turns on the spot)."""
        lead = _lead(way)
        trail = (BACK, FRONT, RIGHT, LEFT)[lead]
        done = moving and bool(w.band[lead] and g[lead] == FLOOR and g[trail] == REFLECTIVE)
        w.band |= w.floor & (g == REFLECTIVE)
        w.floor |= g == FLOOR
        return done

    def _free(self, robot, w: WalkView, o, g, action, walk: bool) -> bool | None:
        robot.leds[:] = BLUE
        self._still(action)
        band = not walk and self._band_end(w, g, 0.0, abs(self.light(o)) < math.pi / 4) and not w.over_hole
        if self.ctl._green(o) is not None:
            robot.flags.add("conn-slot-detected")
            return False
        w.ignore = max(0.0, w.ignore - self.dt)
        w.calm = max(0.0, w.calm - self.dt)
        robot.shy = max(0.0, robot.shy - self.dt)
        if w.mode == "wait":
            return self._wait(robot, w, o)
        if w.mode == "hole":  # face the light at the gap, so that a line grows square to it
            if self._turn_to(action, self.light(o)):
                return self._task(robot, w, "hole-detected", o, action)
            return None
        if w.mode == "object":
            return self._object(robot, w, o, action)
        if w.mode == "edge":
            return self._edge(robot, w, o, g, action)
        if w.mode == "giveway":
            return self._give_way(w, o, action)
        if self._paused(o, w):
            return None
        if self._object_ahead(o, g) and w.ignore <= 0 and robot.shy <= 0:
            w.mode, w.phase = "object", "face"
            return self._object(robot, w, o, action)
        bars = IS_BAR[g]
        if bars.any():
            if walk:
                robot.flags.add(CUE_OF[int(g[bars][0])])
                return False
            return self._start_edge(w, o, clear=True, action=action, g=g)
        b = self.light(o)
        toward = g[FRONT] in DROPS or (g[LEFT] in DROPS and b > 0) or (g[RIGHT] in DROPS and b < 0)
        if not walk and toward and IS_SHINY[g].any():
            # the bridged hole, ahead or, met at a slant in a crowd, beside toward the light
            # (not one crossed, behind): find its bar codes
            return self._start_edge(w, o, clear=False, action=action, g=g)
        if g[FRONT] in DROPS:
            if walk:
                robot.flags.add("hole-detected")
                # the walk goes on, after the script's retreat, turned away from the hole: on its
                # old heading it would only meet the hole again
                way = 1.0 if fast.uniform(robot._n, 0.0, 1.0) < 0.5 else -1.0
                robot.turn = way * fast.uniform(robot._n, *self.p.hole_turn)
                robot.leg = fast.uniform(robot._n, 2.0, 8.0)
                return False
            w.mode = "hole"
            return None
        if walk and IS_SHINY[g].any():  # keep off reflective floor, as off an obstacle
            robot.leg = 0.0
            away = _wrap(b + math.pi)
            lead = _lead(b)
            beyond = g[(BACK, FRONT, RIGHT, LEFT)[lead]] in SHINY and g[lead] not in SHINY
            if (g[BACK] in SHINY or beyond) and not IS_DROP[g].any():
                # on it, or met from beyond (the light's side): get off it, or back across it,
                # away from the light (not over the bridged hole behind it, though); robots in
                # the way: along it, to the left or the right (a huddle on the band would
                # otherwise turn on the spot for good)
                for way in (away, _wrap(away + math.pi / 2), _wrap(away - math.pi / 2)):
                    if self._glide_clear(o, action, way, self.bot.cruise_speed):
                        return None
            if not w.turn:  # turn toward the freer side, and keep turning that way until off it
                prox = o[6:14]
                crowd = (prox[5] + prox[6] + prox[7]) - (prox[1] + prox[2] + prox[3])  # right − left
                w.turn = (1.0 if crowd > 0 else -1.0) if crowd else (-1.0 if g[LEFT] in SHINY else 1.0)
            self.ctl._wheels(action, 0.0, 2.0 * w.turn)
            return None
        w.turn = 0.0
        if band:
            return False  # the end of the reflective material
        if not walk and self._held_up(w, o):
            if self._robot_ahead(o):  # a crowd: give way
                self._leave(w)
                return None
            return False  # a wall, the arena's end, or an object it may not push: the obstacle met
        self.ctl._wander(robot, o, None, action, phototaxis=not walk)
        return None

    def _paused(self, o, w: WalkView) -> bool:
        """Stop while a structure grows close ahead (at most ``yield_time``)."""
        if not self._red_ahead(self.leds(o), w):
            w.paused = 0.0
            return False
        w.paused += self.dt
        if w.paused > self.p.yield_time:
            w.calm, w.paused = self.p.yield_time, 0.0
            return False
        return True

    def _task(self, robot, w: WalkView, flag: str, o, action, wait: bool = True) -> bool | None:
        """End with ``flag``, unless this robot should let another one start the task first."""
        if wait and self.must_yield(o, w):
            w.mode, w.flag, w.waited = "wait", flag, 0.0
            return None
        robot.flags.add(flag)
        return False

    def _wait(self, robot, w: WalkView, o) -> bool | None:
        w.waited += self.dt
        if w.waited > self.p.yield_time:
            w.calm = self.p.yield_time
        if w.waited > self.p.yield_time or not self.must_yield(o, w):
            robot.flags.add(w.flag)
            return False
        return None

    # -------------------------------------------------- the bridge: find a bar code
    def _start_edge(self, w: WalkView, o, clear: bool, action, g) -> bool | None:
        b = self.light(o)
        w.mode, w.phase, w.side = "edge", "turn", 1.0 if b >= 0 else -1.0
        w.goal, w.armed = (1.0 if clear else 0.0), False  # 1: first get off the bar code it ran into
        w.bumps = 0.0
        w.over_hole |= not clear
        return None

    def _robot_ahead(self, o) -> bool:
        """A lit LED within ``crowd_range`` in front: a robot, not a wall, blocks the way."""
        lit = self.leds(o)
        return bool(((lit[:, 0] > 0) & (lit[:, 2] <= self.p.crowd_range)).any())

    def _leave(self, w: WalkView) -> None:
        """Give way: back away (distance drawn into ``goal``), then rest (time into ``seen``)."""
        w.mode, w.phase, w.dist, w.jam = "giveway", "away", 0.0, 0.0
        w.goal = fast.uniform(w._n, *self.p.leave_distance)
        w.seen = fast.uniform(w._n, *self.p.rest_time)
        w.floor[:], w.band[:] = False, False  # the way back in is a new approach

    def _held_up(self, w: WalkView, o) -> bool:
        """Phototaxis held up ahead for ``jam_time`` (seconds free count ``jam_decay`` off)."""
        prox = o[6:14]
        if max(prox[0], prox[1], prox[7]) > 0.2:  # _wander's obstacle ahead
            w.jam += self.dt
        else:
            w.jam = max(0.0, w.jam - self.p.jam_decay * self.dt)
        return w.jam >= self.p.jam_time

    def _give_way(self, w: WalkView, o, action) -> bool | None:
        b = self.light(o)
        if w.phase == "away":  # straight back from the light, unless something is behind
            w.dist += self.bot.cruise_speed * self.dt
            if w.dist >= w.goal or not self._glide_clear(o, action, _wrap(b + math.pi),
                                                         self.bot.cruise_speed):
                w.phase, w.dist = "rest", 0.0
            return None
        w.dist += self.dt  # rest
        if w.dist >= w.seen:
            w.mode, w.phase = "go", ""
        return None

    def _edge(self, robot, w: WalkView, o, g, action) -> bool | None:
        p = self.p
        b = self.light(o)
        target = -w.side * math.pi / 2  # the light's bearing while going along the edge
        hole_side = RIGHT if w.side > 0 else LEFT
        if w.phase in ("turn", "seek", "measure") and self._paused(o, w):
            return None
        if w.phase == "turn":
            if self._turn_to(action, _wrap(b - target)):
                w.phase = "seek"
            return None
        if w.phase in ("seek", "measure"):
            prox = o[6:14]
            code = int(g[hole_side])
            if max(prox[0], prox[1], prox[7]) > p.blocked:  # a wall or a robot: turn back
                if self._robot_ahead(o):
                    w.bumps += 1.0
                    if w.bumps >= p.edge_patience:
                        self._leave(w)
                        return None
                # (a bar code under the sensor then is one to get off first, and measure anew)
                w.side, w.phase, w.goal, w.armed = -w.side, "turn", float(code in BARS), False
                return None
            tilt = w.side * _wrap(b - target)  # heading's tilt toward the hole
            lag = -self.p.sensor_reach * math.sin(tilt)  # the hole-side sensor's place along the edge
            if w.phase == "seek":
                if code in (REFLECTIVE, FLOOR):
                    if w.goal > 0:  # it was on a bar code met midway: off it, now back over it
                        w.goal, w.side, w.phase = 0.0, -w.side, "turn"
                        return None
                    w.armed = True  # a code read from here on is read from its edge
                elif code in BARS and not w.armed:
                    w.goal = 1.0
                elif code in BARS:  # positions along the edge are those of the sensor reading it
                    w.code, w.dist, w.phase = code, 0.0, "measure"
                    w.goal = w.seen = lag
            else:  # measure: from the first reading of the code to the last
                w.dist += p.edge_speed * math.cos(tilt) * self.dt
                if code == w.code:
                    w.goal = w.dist + lag
                elif code in (REFLECTIVE, FLOOR) and w.dist - w.goal > p.bar_exit:
                    return self._measured(w)
            near = g[hole_side] in DROPS or g[FRONT] in DROPS
            aim = target + (-w.side if near else w.side) * p.edge_tilt
            speed = 0.0 if g[FRONT] in DROPS else p.edge_speed
            self.ctl._wheels(action, speed, float(np.clip(3.0 * _wrap(b - aim), -p.turn_rate, p.turn_rate)))
            return None
        if w.phase == "back":  # to the bar code's middle, shifted toward the other pipe
            step = p.edge_speed * self.dt
            w.dist += step
            if w.dist >= abs(w.goal):
                w.phase = "face"
                return None
            self.ctl._wheels(action, -math.copysign(p.edge_speed, w.goal),
                             float(np.clip(3.0 * _wrap(b - target), -p.turn_rate, p.turn_rate)))
            return None
        # face the light, then the cue is met
        if self._turn_to(action, b):
            return self._task(robot, w, CUE_OF[w.code], o, action)
        return None

    def _measured(self, w: WalkView) -> None:
        """Past the bar code, read from ``w.seen`` to ``w.goal`` along the edge, the robot now at
        ``w.dist``: back up to the code's middle, shifted toward the other pipe (the left pipe
        lies at the right one's left, as seen facing the light)."""
        toward = 1.0 if w.code == RIGHT_BAR else -1.0
        w.goal = w.dist - (w.seen + w.goal) / 2 - w.side * toward * self.p.pair_shift
        w.dist, w.phase = 0.0, "back"
        return None

    # -------------------------------------------------- objects: stand behind, face the light
    def _object(self, robot, w: WalkView, o, action) -> bool | None:
        p = self.p
        ahead = o[self.obj] > 0
        step = p.scan_speed * self.dt
        if w.phase == "face":
            if self._turn_to(action, self.light(o)):
                if not ahead:
                    return self._give_up(w)
                w.phase, w.dist = "left", 0.0
            return None
        if w.dist > (2 * p.scan_reach if w.phase == "right" else p.scan_reach):
            return self._give_up(w)
        w.dist += step
        if w.phase == "left":  # sideways until the object is no longer ahead
            if not ahead:
                w.phase, w.dist, w.seen = "right", 0.0, 0.0
            self._glide(action, p.scan_speed, math.pi / 2)
        elif w.phase == "right":  # ... and the other way until it is no longer ahead again
            w.seen = max(w.seen, float(ahead))
            if w.seen and not ahead:
                w.phase, w.goal, w.dist = "centre", w.dist / 2, 0.0
            self._glide(action, p.scan_speed, -math.pi / 2)
        elif w.phase == "centre":
            if w.dist >= w.goal:
                w.phase, w.dist = "out", 0.0
            self._glide(action, p.scan_speed, math.pi / 2)
        elif w.phase == "out":  # back to where it just stops being ahead
            if not ahead:
                w.phase, w.dist = "in", 0.0
            self._glide(action, -p.scan_speed, 0.0)
        else:  # "in": the shovel's place
            if w.dist >= p.object_approach:
                self._still(action)
                if not self._helper_in_view(o):  # nobody to grow a shovel with: search on
                    return self._give_up(w)
                return self._task(robot, w, "object-detected", o, action)
            self._glide(action, p.scan_speed, 0.0)
        return None

    def _helper_in_view(self, o: np.ndarray) -> bool:
        """A free robot's (blue) LED within ``helper_range``."""
        lit = self.leds(o)
        return bool(((lit[:, 3] == BLUE) & (lit[:, 2] <= self.p.helper_range)).any())

    def _give_up(self, w: WalkView) -> None:
        w.mode, w.phase, w.ignore = "go", "", self.p.object_ignore
        return None

    # -------------------------------------------------- a wait that is over
    def held_too_long(self, robot) -> bool:
        """In ``OpenConnSlot()`` or ``ReceiveRuleID()``, by a robot that grips another and
        that no robot grips (the caller's test): once the statement has lasted ``hold_patience``,
        the robot lets go (``receivedruleid`` unset) and the statement ends. True then."""
        robot.timer += self.dt
        if robot.timer <= self.p.hold_patience:
            return False
        robot.gripper, robot.rule_id = False, None
        robot.leds[:] = BLUE
        return True

    # -------------------------------------------------- a lapsed invitation
    def slot_lapse(self, robot, o: np.ndarray, action: np.ndarray) -> bool | None:
        """``OpenConnSlot()`` of a robot that grips none (alone, or the root of its structure)
        and that no robot has gripped for its patience (``slot_patience`` times a factor drawn
        from 0.5..1.5 as the slot opens): it closes the slot, forgets the task it had met (its
        conditions read the sensors only), ignores objects for ``lapse_ignore`` and backs away
        from the light ``lapse_distance``, dragging the robots gripping it; then the statement
        ends. None while it waits."""
        w: WalkView = robot.ts
        if w.goal == 0.0:
            w.goal = self.p.slot_patience * fast.uniform(robot._n, 0.5, 1.5)
        w.time += self.dt
        if o[self.grip] > 0:
            w.time = 0.0  # part of a structure that waits for its robots ...
            if o[self.grip + 1] <= 0 and self.held_too_long(robot):
                return False  # ... for too long: it lets go
        if w.time <= w.goal:
            return None
        robot.leds[:] = BLUE
        robot.flags.clear()
        robot.shy = self.p.lapse_ignore
        way = _wrap(self.light(o) + math.pi)
        backing = w.time - w.goal
        if (w.dist >= self.p.lapse_distance or self._drop_toward(o, way)
                or backing > 2 * self.p.lapse_distance / self.bot.cruise_speed):
            return False
        if self._glide_clear(o, action, way, self.bot.cruise_speed):
            w.dist += self.bot.cruise_speed * self.dt
        return None

    def _drop_toward(self, o: np.ndarray, way: float) -> bool:
        """Whether the ground sensor nearest bearing ``way`` reads a hole or a pipe."""
        return bool(self.ground(o)[_lead(way)] in DROPS)

    # -------------------------------------------------- retreat
    def retreat(self, robot, o: np.ndarray, action: np.ndarray, seconds: float | None) -> bool | None:
        """``Retreat(t)``: back off for ``t`` s, turning while the way behind is blocked;
        ``Retreat()``: move away from the light until no sensor reads reflective floor (at once
        if none does), waiting while the way is blocked, for at most ``retreat_limit``. Neither
        goes over a hole."""
        w: WalkView = robot.ts
        robot.gripper = False
        w.time += self.dt
        self._still(action)
        g = self.ground(o)
        if seconds is None:
            if w.time > self.p.retreat_limit:
                return False
            if not IS_SHINY[g].any():
                return False  # off reflective floor (or never on it)
            way = _wrap(self.light(o) + math.pi)
        else:
            if w.time > seconds:
                return False
            way = math.pi
        if self._drop_toward(o, way):
            return False
        if not self._glide_clear(o, action, way, self.bot.cruise_speed) and seconds is not None:
            self.ctl._wheels(action, 0.0, 1.5)  # the way behind is blocked: turn until it is not
        return None

    def _glide_clear(self, o: np.ndarray, action: np.ndarray, way: float, speed: float) -> bool:
        """Glide toward bearing ``way`` unless the proximity sensors that way see something
        (then stand still); True when it glides."""
        sector = round(way / (math.pi / 4)) % 8
        prox = o[6:14]
        if max(prox[sector], prox[(sector + 1) % 8], prox[(sector - 1) % 8]) > self.p.blocked:
            return False
        self._glide(action, speed, way)
        return True
