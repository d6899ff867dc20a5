"""Simulated s-bots: grippers that connect robots during an episode, the LED ring, and the entity graph."""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass

import numba
import numpy as np
import pymunk

from swarmenv.sim.world import RobotSpec, World

try:  # pymunk's own C function: check_loads reads every grip's impulses in one compiled pass
    from pymunk._chipmunk_cffi import ffi as _ffi
    from pymunk._chipmunk_cffi import lib as _lib
    _IMPULSE = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.c_uint64)(
        int(_ffi.cast("uintptr_t", _ffi.addressof(_lib, "cpConstraintGetImpulse"))))
except (ImportError, AttributeError):  # pragma: no cover - other pymunk builds read the property
    _IMPULSE = None

__all__ = ["COLOURS", "LED_RGB", "SLOTS", "SLOT_BEARINGS", "SBotSpec", "SBots", "slot_of"]


def _handle(joint: pymunk.Constraint) -> int:
    """The address of a joint's C struct."""
    return int(_ffi.cast("uintptr_t", joint._constraint))


@numba.njit(cache=True)
def _nearest_ring(pos, tx, ty, radius, me, gone):
    """The robot whose ring is nearest the point (tx, ty), but robot ``me`` and the ``gone``,
    and that gap: ``np.argmin`` of ``np.linalg.norm(pos - tip, axis=-1) - radius`` (the first
    least, or the first NaN), ``(-1, inf)`` for none."""
    best, best_gap = -1, np.inf
    for k in range(pos.shape[0]):
        if k == me or gone[k]:
            continue
        dx, dy = pos[k, 0] - tx, pos[k, 1] - ty
        gap = np.sqrt(dx * dx + dy * dy) - radius
        if gap != gap:
            return k, gap
        if best < 0 or gap < best_gap:
            best, best_gap = k, gap
    return best, best_gap


@numba.njit(cache=True)
def _newest(gripping, since, out) -> None:
    """``out[j]``: the robot gripping robot ``j`` whose grip formed last (largest ``since``:
    grips form one at a time, no two share one), −1 if none."""
    out[:] = -1
    for i in range(gripping.shape[0]):
        j = gripping[i]
        if j >= 0 and (out[j] < 0 or since[i] > since[out[j]]):
            out[j] = i


@numba.njit(cache=True)
def _overloaded(impulse, handles, limit, torque_limit, out) -> int:
    """Robots whose grip (C joints ``handles[i]``: pivot, gear; 0 for none) took an impulse
    ``impulse(joint)`` of at least ``limit`` (pivot) or ``torque_limit`` (gear), into ``out``;
    how many."""
    n = 0
    for i in range(handles.shape[0]):
        if handles[i, 0] and (impulse(handles[i, 0]) >= limit or impulse(handles[i, 1]) >= torque_limit):
            out[n] = i
            n += 1
    return n

SLOTS = ("front-left", "left", "back-left", "back", "back-right", "right", "front-right")
"""Connection slots on the ring, every 45° counter-clockwise from the front (the gripper)."""
SLOT_BEARINGS = {name: math.radians(45.0 * (i + 1)) for i, name in enumerate(SLOTS)}
"""Bearing of each slot's grip point in the robot's frame (radians, counter-clockwise)."""
COLOURS = ("off", "red", "green", "blue")
"""LED colours by code."""
LED_RGB = ((60, 60, 60), (230, 40, 40), (40, 200, 60), (50, 90, 235))
"""How each LED colour code is drawn."""


@dataclass(frozen=True)
class SBotSpec:
    """Physical parameters of a simulated s-bot (docs/self-assembly.md)."""

    radius: float = 0.058
    """Radius of the body and turret ring in metres (the s-bot is 116 mm across)."""
    mass: float = 0.66
    """Mass in kilograms."""
    cruise_speed: float = 0.1
    """Speed of ordinary driving in m/s."""
    max_speed: float = 0.2
    """Speed with both tracks at full drive, in m/s."""
    wheel_base: float = 0.09
    """Distance between the tracks in metres."""
    drive_force: float = 4.0
    """Largest force the tracks exert (N)."""
    rolling_force: float = 1.5
    """Resistance of a robot whose tracks are idle (N): what a gripping robot drags."""
    grip_reach: float = 0.015
    """How far beyond its own ring the gripper tip reaches (m)."""
    grip_tolerance: float = 0.01
    """How close the tip must come to another robot's ring to grip it (m)."""
    grip_force: float = 12.0
    """Load at which a connection breaks (N); the joint never pulls harder."""
    slot_tolerance: float = math.radians(22.5)
    """A grip this close (radians) to a slot's bearing fills that slot."""

    @property
    def robot(self) -> RobotSpec:
        """The drive parameters, as the shared world understands them."""
        return RobotSpec(self.radius, self.mass, self.max_speed, self.wheel_base, self.drive_force)


def slot_of(bearing: float, tolerance: float = math.radians(22.5)) -> str | None:
    """The slot at a bearing on the ring (robot frame), or None if it is no slot's (the
    front, where the robot's own gripper is, or between slots beyond the tolerance)."""
    b = math.remainder(bearing, 2 * math.pi)
    for name, at in SLOT_BEARINGS.items():
        if abs(math.remainder(b - at, 2 * math.pi)) <= tolerance:
            return name
    return None


class SBots:
    """The s-bots of one :class:`World`, with the connections they make and break.

    Robot ``i`` grips at most one other robot (``gripping[i]``, −1 for none); any number
    may grip one robot's ring. A grip is a pivot joint at the gripper tip and a gear joint
    locking the two headings, both limited to ``grip_force``: a connection never pulls
    harder than that, and one loaded beyond it (read from the joints' impulses after a
    step) breaks, as opening the gripper does.
    """

    def __init__(self, world: World, spec: SBotSpec, n: int) -> None:
        self.world, self.spec, self.n = world, spec, n
        self.first = len(world.robots)
        world.add_robots(spec.robot, n)
        self.gripping = np.full(n, -1, dtype=np.int64)
        self.slot = np.full(n, -1, dtype=np.int64)  # slot index filled (0..6), −1 for no slot
        self.leds = np.zeros((n, 8), dtype=np.int8)  # colour code of each ring sector
        self.passive = np.zeros(n, dtype=bool)
        self.gone = np.zeros(n, dtype=bool)  # fallen robots: out of play, never gripped again
        self.since = np.zeros(n, dtype=np.int64)  # when each grip formed (a running count)
        self.broken = 0  # connections broken by overload so far
        self._joints: dict[int, tuple[pymunk.Constraint, ...]] = {}
        # the joints' C structs, for check_loads' compiled pass (row i: robot i's grip; 0: none)
        self._handles = np.zeros((n, 2), dtype=np.uint64)

    def body(self, i: int) -> pymunk.Body:
        return self.world.robots[self.first + i]

    def tips(self, pos: np.ndarray, angle: np.ndarray) -> np.ndarray:
        """Gripper tip positions ``[n, 2]`` for robot poses."""
        r = self.spec.radius + self.spec.grip_reach
        return pos + r * np.stack([np.cos(angle), np.sin(angle)], -1)

    def grip(self, i: int, pos: np.ndarray, angle: np.ndarray) -> int:
        """Close robot ``i``'s gripper: it grips the nearest robot whose ring its tip
        touches and returns its index, or −1 if there is none (or it already grips)."""
        if self.gripping[i] >= 0 or self.gone[i]:
            return -1
        tip = self.tips(pos[i], angle[i])
        j, gap = _nearest_ring(np.ascontiguousarray(pos, dtype=np.float64), float(tip[0]), float(tip[1]),
                               self.spec.radius, i, self.gone)
        if j < 0 or gap > self.spec.grip_tolerance:
            return -1
        # the grip point is where the tip meets j's ring
        d = tip - pos[j]
        bearing = math.atan2(d[1], d[0]) - angle[j]
        slot = slot_of(bearing, self.spec.slot_tolerance)
        point = pos[j] + self.spec.radius * d / max(float(np.linalg.norm(d)), 1e-12)
        a, b = self.body(i), self.body(j)
        self._joints[i] = self.world.pin(a, b, (float(point[0]), float(point[1])),
                                         max_force=self.spec.grip_force)
        if _IMPULSE is not None:
            self._handles[i] = [_handle(joint) for joint in self._joints[i]]
        self.gripping[i] = j
        self.slot[i] = SLOTS.index(slot) if slot is not None else -1
        self.since[i] = self.since.max() + 1
        return j

    def release(self, i: int) -> None:
        """Open robot ``i``'s gripper."""
        joints = self._joints.pop(i, None)
        if joints is not None:
            self.world.unpin(joints)
            self._handles[i] = 0
        self.gripping[i] = -1
        self.slot[i] = -1

    def fall(self, i: int) -> None:
        """Robot ``i`` fell: its connections open, its LEDs go off, it stops colliding and
        driving where it is, and no robot grips it again."""
        for j in [i, *np.flatnonzero(self.gripping == i)]:
            self.release(int(j))
        self.gone[i] = True
        self.leds[i] = 0
        self.world.freeze_robot(self.first + i)

    def check_loads(self, dt: float) -> list[int]:
        """Break the connections loaded beyond ``grip_force`` in the last step of ``dt``
        seconds; returns the robots whose grip broke."""
        limit = 0.999 * self.spec.grip_force * dt  # a saturated joint is overloaded
        lever = self.spec.radius + self.spec.grip_reach
        if _IMPULSE is not None:
            out = np.empty(self.n, dtype=np.int64)
            hit = out[:_overloaded(_IMPULSE, self._handles, limit, limit * lever, out)]
            # released in the order the grips formed (as the joints' dict holds them): a
            # removal reorders the space's joints, and so the solver's sums
            gone = [int(i) for i in hit[np.argsort(self.since[hit])]] if len(hit) else []
        else:  # pragma: no cover
            gone = [i for i, (pivot, gear) in self._joints.items()
                    if pivot.impulse >= limit or gear.impulse >= limit * lever]
        for i in gone:
            self.release(i)
        self.broken += len(gone)
        return gone

    def set_passive(self, passive: np.ndarray) -> None:
        """Idle tracks (``True``) only roll: such robots resist with ``rolling_force``."""
        passive = np.asarray(passive, dtype=bool)
        for i in np.nonzero(passive != self.passive)[0]:
            pivot, gear = self.world.drives[self.first + i]
            force = self.spec.rolling_force if passive[i] else self.spec.drive_force
            pivot.max_force = force
            gear.max_force = force * self.spec.wheel_base / 2
        self.passive = passive.copy()

    def gripped_by(self) -> np.ndarray:
        """How many robots grip each robot's ring ``[n]``."""
        held = self.gripping[self.gripping >= 0]
        return np.bincount(held, minlength=self.n)

    def newest_gripper(self) -> np.ndarray:
        """For each robot, the robot that gripped it last, −1 if none ``[n]``."""
        out = np.empty(self.n, dtype=np.int64)
        _newest(self.gripping, self.since, out)
        return out

    def pairs(self) -> list[tuple[int, int]]:
        """The connections as ``(gripping_robot, gripped_robot)``, by gripping robot."""
        return [(int(i), int(self.gripping[i])) for i in np.flatnonzero(self.gripping >= 0)]

    def graph(self) -> list[list]:
        """The connections as ``[gripping_robot, gripped_robot, slot]`` (slot names of
        ``SLOTS``; ``None`` for a grip that fills no slot)."""
        return [[i, j, SLOTS[self.slot[i]] if self.slot[i] >= 0 else None] for i, j in self.pairs()]

    def entities(self) -> list[frozenset[int]]:
        """Connected robots, as sets (a robot alone is an entity of one)."""
        parent = list(range(self.n))

        def root(x: int) -> int:
            while parent[x] != x:
                parent[x] = parent[parent[x]]
                x = parent[x]
            return x

        for i, j in self.pairs():
            parent[root(i)] = root(j)
        groups: dict[int, set[int]] = {}
        for i in range(self.n):
            groups.setdefault(root(i), set()).add(i)
        return [frozenset(g) for g in groups.values()]
