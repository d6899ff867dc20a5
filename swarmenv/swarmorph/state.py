"""The interpreter's state of every robot as arrays ``[B, R, ...]``, and per-robot views of it.

The compiled steps (:mod:`swarmenv.swarmorph.fast`) read and write the arrays of all robots
at once; the Python behaviours read and write one robot's row through :class:`RobotView`
and :class:`WalkView`, whose attributes are the old per-robot fields. Names (a walk's mode,
the condition a wait ends with) are stored as their index in the tuples below.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from swarmenv.swarmorph.program import FLAGS, Program

__all__ = ["MODES", "PHASES", "RobotStore", "RobotView", "WalkView"]

MODES: tuple[str, ...] = ("go", "edge", "object", "wait", "entity", "hole", "giveway")
"""What a robot does in its ``Phototaxis()`` / ``RandomWalk()`` on the terrain."""
PHASES: tuple[str, ...] = ("", "turn", "seek", "measure", "back", "face", "left", "right",
                           "centre", "out", "in", "away", "rest")
"""The step of a mode (the bridge search's and the object placement's)."""
WAIT_FLAGS: tuple[str, ...] = ("", *FLAGS)
"""The condition a wait at a task ends with ("" for none)."""

# float fields: the robot's, then its walk's
TIMER, TURN, UNSEEN, LEG, SHY = range(5)
(W_SIDE, W_DIST, W_GOAL, W_SEEN, W_WAITED, W_PAUSED, W_CALM, W_IGNORE, W_TIME, W_TURN, W_BUMPS,
 W_JAM) = range(5, 17)
W_END = 17
ARG = 17  # the number the instruction at pc takes (a timed Retreat's seconds), set with OP
N_FLOATS = 18
# int fields
PC, FRESH, COUNT, NOTES, RULE_ID, FLAG_BITS, GRIPPER = range(7)
W_MODE, W_PHASE, W_CODE, W_FLAG, W_OVER_HOLE, W_SET_OFF, W_ARMED = range(7, 14)
OP = 14  # what the instruction at pc is (swarmenv.swarmorph.fast's OP_*)
KEY, DRAWS = 15, 16  # on the terrain, the robot's own random stream: its key, draws taken
N_INTS = 17
NO_RULE = -1
"""``rule_id`` of a robot that has received none."""

WALK_FLOATS = np.zeros(W_END - W_SIDE)
WALK_FLOATS[W_SIDE - W_SIDE] = 1.0  # along a hole's edge: +1 toward the left of the light
WALK_INTS = np.zeros(OP - W_MODE, dtype=np.int64)


class RobotStore:
    """Every robot's interpreter state in ``n_worlds`` worlds of ``n_robots``."""

    def __init__(self, n_worlds: int, n_robots: int, blue: int) -> None:
        shape = (n_worlds, n_robots)
        self.floats = np.zeros((*shape, N_FLOATS))
        self.floats[..., UNSEEN] = 1e9
        self.floats[..., W_SIDE:W_END] = WALK_FLOATS
        self.ints = np.zeros((*shape, N_INTS), dtype=np.int64)
        self.ints[..., FRESH] = 1
        self.ints[..., RULE_ID] = NO_RULE
        self.leds = np.full((*shape, 8), blue, dtype=np.int8)
        self.ground = np.zeros((*shape, 8), dtype=np.bool_)
        """A walk's ground memory: sensors that read floor (0:4), then reflective floor (4:8)."""
        self.inbox = np.zeros(shape, dtype=np.int64)
        """Symbols each robot's inbox (a Python list) held after its last Python step."""

    def reset_walk(self, b: int, i: int) -> None:
        """Robot ``i`` of world ``b`` starts a new behaviour: a fresh walk state."""
        self.floats[b, i, W_SIDE:W_END] = WALK_FLOATS
        self.ints[b, i, W_MODE:OP] = WALK_INTS
        self.ground[b, i] = False


class _Float:
    def __init__(self, k: int) -> None:
        self.k = k

    def __get__(self, obj, cls=None) -> float:
        return float(obj._f[self.k])

    def __set__(self, obj, value: float) -> None:
        obj._f[self.k] = value


class _Int(_Float):
    def __get__(self, obj, cls=None) -> int:
        return int(obj._n[self.k])

    def __set__(self, obj, value: int) -> None:
        obj._n[self.k] = value


class _Bool(_Int):
    def __get__(self, obj, cls=None) -> bool:
        return bool(obj._n[self.k])


class _Name(_Int):
    def __init__(self, k: int, names: tuple[str, ...]) -> None:
        super().__init__(k)
        self.names, self.index = names, {n: j for j, n in enumerate(names)}

    def __get__(self, obj, cls=None) -> str:
        return self.names[obj._n[self.k]]

    def __set__(self, obj, value: str) -> None:
        obj._n[self.k] = self.index[value]


class FlagSet:
    """A robot's set condition flags, a bit each in its row (a set of names to the code)."""

    __slots__ = ("_n",)

    def __init__(self, ints: np.ndarray) -> None:
        self._n = ints

    def add(self, name: str) -> None:
        self._n[FLAG_BITS] |= 1 << FLAGS.index(name)

    def clear(self) -> None:
        self._n[FLAG_BITS] = 0

    def __contains__(self, name: object) -> bool:
        return name in FLAGS and bool(self._n[FLAG_BITS] >> FLAGS.index(name) & 1)  # type: ignore[arg-type]

    def __iter__(self) -> Iterator[str]:
        return (f for f in FLAGS if f in self)

    def __len__(self) -> int:
        return sum(1 for _ in self)

    def __eq__(self, other: object) -> bool:
        return set(self) == set(other) if isinstance(other, (set, frozenset, FlagSet)) else NotImplemented

    def __repr__(self) -> str:
        return repr(set(self))


class WalkView:
    """One robot's state in its current ``Phototaxis()``, ``RandomWalk()`` or ``Retreat`` on the terrain."""

    __slots__ = ("_f", "_n", "band", "floor")
    mode = _Name(W_MODE, MODES)
    """go, edge (bridge search), object (placing itself), wait (yield), entity, hole, giveway
    (backing out of a crowd, then resting)."""
    phase = _Name(W_PHASE, PHASES)
    side = _Float(W_SIDE)
    """Along a hole's edge: +1 toward the left of the light."""
    dist = _Float(W_DIST)
    """Odometry of the current phase (m)."""
    goal = _Float(W_GOAL)
    code = _Int(W_CODE)
    """The bar code found."""
    seen = _Float(W_SEEN)
    """Object: seen again (0/1); bar code: where it was first read."""
    flag = _Name(W_FLAG, WAIT_FLAGS)
    """The condition a wait ends with."""
    waited = _Float(W_WAITED)
    """Seconds waited at a task."""
    paused = _Float(W_PAUSED)
    """Seconds stopped for a structure in view."""
    calm = _Float(W_CALM)
    """Seconds left disregarding structures in view."""
    ignore = _Float(W_IGNORE)
    """Seconds left ignoring objects."""
    time = _Float(W_TIME)
    turn = _Float(W_TURN)
    """Random walk: the way it turns (±1) away from reflective floor, 0 if not."""
    bumps = _Float(W_BUMPS)
    """Along a hole's edge: times it turned back for a robot ahead."""
    jam = _Float(W_JAM)
    """Phototaxis: seconds held up by robots ahead (less ``jam_decay`` a second while free)."""
    over_hole = _Bool(W_OVER_HOLE)
    """A sensor has read a hole or a pipe during this behaviour."""
    set_off = _Bool(W_SET_OFF)
    armed = _Bool(W_ARMED)
    """Along a hole's edge: the sensor has read reflective floor since the last turn."""

    def __init__(self, floats: np.ndarray, ints: np.ndarray, ground: np.ndarray) -> None:
        self._f, self._n = floats, ints
        self.floor, self.band = ground[:4], ground[4:]  # views: ``|=`` writes the store


class RobotView:
    """One robot's interpreter state: its program, what it sends and receives, and its row of
    the store."""

    __slots__ = (
        "_b",
        "_code",
        "_f",
        "_i",
        "_n",
        "_store",
        "flags",
        "inbox",
        "leds",
        "program",
        "queue",
        "received",
        "ts",
    )
    fresh = _Bool(FRESH)
    """The current instruction has not run yet."""
    timer = _Float(TIMER)
    count = _Int(COUNT)
    notes = _Int(NOTES)
    """Notifications from robots gripping me, not yet taken."""
    gripper = _Bool(GRIPPER)
    turn = _Float(TURN)
    """Random walk: time left turning (signed: direction)."""
    unseen = _Float(UNSEEN)
    """Seconds since a slot was last in view."""
    leg = _Float(LEG)
    """Random walk: time left on this straight leg."""
    shy = _Float(SHY)
    """Terrain: seconds left ignoring objects (it left a shovel that did not grow)."""

    def __init__(self, store: RobotStore, b: int, i: int, program: Program, code: list[tuple]) -> None:
        self._f, self._n = store.floats[b, i], store.ints[b, i]
        self.program, self.code = program, code
        self.queue: list[int] = []  # symbols of the message being sent
        self.inbox: list[int] = []  # symbols from the robot I grip, this connection
        self.received: Program | None = None
        self._store, self._b, self._i = store, b, i
        self.leds = store.leds[b, i]
        self.flags = FlagSet(self._n)
        self.ts = WalkView(self._f, self._n, store.ground[b, i])

    @property
    def pc(self) -> int:
        """The program counter: the index in ``code`` of the instruction it runs."""
        return int(self._n[PC])

    @pc.setter
    def pc(self, value: int) -> None:
        # what the instruction there is, the compiled steps learn again from Python's next step
        self._n[PC], self._n[OP] = value, 0

    @property
    def code(self) -> list[tuple]:
        """The compiled program it runs (``interpreter.compile_program``)."""
        return self._code

    @code.setter
    def code(self, value: list[tuple]) -> None:
        self._code = value
        self._n[OP] = 0

    @property
    def rule_id(self) -> int | None:
        value = int(self._n[RULE_ID])
        return None if value == NO_RULE else value

    @rule_id.setter
    def rule_id(self, value: int | None) -> None:
        self._n[RULE_ID] = NO_RULE if value is None else value

    def reset_walk(self) -> None:
        """A new behaviour starts: its walk state anew."""
        self._store.reset_walk(self._b, self._i)
