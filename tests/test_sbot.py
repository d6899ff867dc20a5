"""Simulated s-bots on real pymunk: grips form on contact, fill their slot, carry, open, break."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from swarmenv.sim.batch import WorldBatch
from swarmenv.sim.drive import wheel_velocities
from swarmenv.sim.sbot import SLOT_BEARINGS, SLOTS, SBots, SBotSpec, slot_of
from swarmenv.sim.world import World

DT, SUB = 0.1, 4
SPEC = SBotSpec()


class Rig:
    """One walled world of s-bots, driven by wheel commands in [-1, 1]."""

    def __init__(self, poses, spec: SBotSpec = SPEC, side: float = 4.0) -> None:
        self.world = World(side, side)
        self.bots = SBots(self.world, spec, len(poses))
        self.io = WorldBatch([self.world])
        xy = np.array([[p[0], p[1]] for p in poses])[None]
        ang = np.array([p[2] for p in poses])[None]
        self.io.place(xy, ang, np.zeros((1, 0, 2)), np.zeros((1, 0)))
        self.spec = spec

    @property
    def pos(self) -> np.ndarray:
        return self.io.robots()[0][:, WorldBatch.fields["pos"]]

    @property
    def angle(self) -> np.ndarray:
        return self.io.robots()[0][:, WorldBatch.fields["angle"]]

    def grip(self, i: int) -> int:
        return self.bots.grip(i, self.pos, self.angle)

    def run(self, wheels, steps: int) -> None:
        wheels = np.asarray(wheels, dtype=float)
        for _ in range(steps):
            vel, omega = wheel_velocities((wheels[None] + 1) / 2, self.angle[None], self.spec.robot)
            self.io.drive(vel, omega)
            self.io.step(DT, SUB)
            self.io.read()
            self.bots.check_loads(DT / SUB)


def _behind(x: float, y: float, gap: float = 0.0, spec: SBotSpec = SPEC):
    """A pose facing +x whose gripper tip is ``gap`` short of the back of a robot at (x, y)."""
    return (x - 2 * spec.radius - spec.grip_reach - gap, y, 0.0)


def test_a_grip_forms_only_when_the_tip_touches_a_ring():
    far = Rig([(2.0, 2.0, 0.0), _behind(2.0, 2.0, gap=0.03)])
    assert far.grip(1) == -1 and far.bots.graph() == []
    near = Rig([(2.0, 2.0, 0.0), _behind(2.0, 2.0, gap=0.005)])
    assert near.grip(1) == 0
    assert near.bots.graph() == [[1, 0, "back"]]
    assert near.grip(1) == -1  # one grip at a time
    assert near.bots.entities() == [frozenset({0, 1})]


@pytest.mark.parametrize("slot", SLOTS)
def test_approaching_head_on_fills_the_slot_at_that_bearing(slot: str):
    spec = SBotSpec()
    b = SLOT_BEARINGS[slot] + 0.3  # 17° off the slot's bearing still fills it
    centre = np.array([2.0, 2.0])
    d = 2 * spec.radius + spec.grip_reach
    x, y = centre + d * np.array([math.cos(b), math.sin(b)])
    rig = Rig([(2.0, 2.0, 0.0), (x, y, b + math.pi)])
    assert rig.grip(1) == 0
    assert rig.bots.graph() == [[1, 0, slot]]


def test_slot_of_rejects_the_front_and_in_between():
    assert slot_of(0.0) is None  # the robot's own gripper
    assert slot_of(math.radians(45 + 22.0)) == "front-left"
    assert slot_of(math.radians(45 + 23.0)) == "left"
    assert slot_of(math.radians(-90)) == "right"


def test_a_gripped_robot_is_carried_and_freed_by_opening():
    rig = Rig([(2.0, 2.0, 0.0), _behind(2.0, 2.0, gap=0.002)])
    rig.bots.set_passive(np.array([True, False]))
    start = rig.pos.copy()
    rig.run([[0, 0], [-1, -1]], 1)  # not gripped: backing off leaves robot 0 behind
    assert np.linalg.norm(rig.pos[0] - start[0]) < 1e-3
    rig = Rig([(2.0, 2.0, 0.0), _behind(2.0, 2.0, gap=0.002)])
    rig.bots.set_passive(np.array([True, False]))
    assert rig.grip(1) == 0
    start = rig.pos.copy()
    rig.run([[0, 0], [-1, -1]], 30)  # 3 s backwards, dragging robot 0
    moved = rig.pos - start
    assert moved[1, 0] < -0.3 and moved[0, 0] < -0.3
    assert np.linalg.norm(moved[0] - moved[1]) < 0.01  # rigidly together
    rig.bots.release(1)
    rig.bots.set_passive(np.array([False, False]))  # on its own again: its tracks brake
    held = rig.pos[0].copy()
    rig.run([[0, 0], [-1, -1]], 20)
    assert np.linalg.norm(rig.pos[0] - held) < 0.01  # opened: robot 0 stays
    assert rig.pos[1, 0] < held[0] - 0.3


def test_an_overloaded_connection_breaks_cleanly_and_a_normal_one_holds():
    strong = Rig([(2.0, 2.0, 0.0), _behind(2.0, 2.0, gap=0.002)])
    strong.grip(1)
    strong.run([[1, 1], [-1, -1]], 50)  # a tug of war at full drive: 2 × 4 N < 12 N
    assert strong.bots.graph() == [[1, 0, "back"]] and strong.bots.broken == 0
    weak_spec = dataclasses.replace(SBotSpec(), grip_force=2.0)
    weak = Rig([(2.0, 2.0, 0.0), _behind(2.0, 2.0, gap=0.002, spec=weak_spec)], spec=weak_spec)
    weak.grip(1)
    weak.run([[1, 1], [-1, -1]], 50)
    assert weak.bots.graph() == [] and weak.bots.broken == 1
    assert np.isfinite(weak.pos).all()
    assert weak.pos[0, 0] - weak.pos[1, 0] > 0.3  # each went its way
    assert len(weak.world.space.constraints) == 2 * 2  # only the drives are left


def test_grips_overloaded_at_once_break_in_the_order_they_formed():
    # three equal tugs of war, gripped in the order 5, 1, 3: they break in the same step, and
    # check_loads (a compiled read of the joints' C impulses) names them in that order, the
    # order the joints' removal must keep (it reorders the space's joints)
    weak = dataclasses.replace(SBotSpec(), grip_force=2.0)
    poses = []
    for y in (1.0, 2.0, 3.0):
        poses += [(2.0, y, 0.0), _behind(2.0, y, gap=0.002, spec=weak)]
    rig = Rig(poses, spec=weak)
    for i in (5, 1, 3):
        assert rig.grip(i) == i - 1
    wheels = np.array([[1, 1], [-1, -1]] * 3, dtype=float)
    broke = []
    for _ in range(50):
        vel, omega = wheel_velocities((wheels[None] + 1) / 2, rig.angle[None], weak.robot)
        rig.io.drive(vel, omega)
        rig.io.step(DT, SUB)
        rig.io.read()
        limit = 0.999 * weak.grip_force * DT / SUB
        lever = weak.radius + weak.grip_reach
        want = [i for i, (pivot, gear) in rig.bots._joints.items()
                if pivot.impulse >= limit or gear.impulse >= limit * lever]
        got = rig.bots.check_loads(DT / SUB)
        assert got == want
        broke += got
        if got:
            break
    assert broke == [5, 1, 3] and rig.bots.broken == 3 and not rig.bots._handles.any()


def test_stress_10000_steps_of_random_grips_and_drives():
    spec = dataclasses.replace(SBotSpec(), grip_force=3.0)
    rng = np.random.default_rng(7)
    n, side = 14, 1.2
    poses = [(0.15 + 0.3 * (k % 4), 0.15 + 0.3 * (k // 4), rng.uniform(-math.pi, math.pi)) for k in range(n)]
    rig = Rig(poses, spec=spec, side=side)
    wheels = rng.uniform(-1, 1, (n, 2))
    grips = 0
    for step in range(10000):
        if step % 20 == 0:
            wheels = rng.uniform(-1, 1, (n, 2))
        for i in np.nonzero(rng.random(n) < 0.05)[0]:
            grips += rig.grip(i) >= 0
        for i in np.nonzero(rng.random(n) < 0.01)[0]:
            rig.bots.release(i)
        rig.run(wheels, 1)
        if step % 500 == 0:
            pos = rig.pos
            assert np.isfinite(pos).all() and np.isfinite(rig.angle).all()
            assert ((pos > 0) & (pos < side)).all()  # nobody leaves the arena
            connections = len(rig.bots.graph())
            assert len(rig.world.space.constraints) == 2 * n + 2 * connections
            assert all(len(e) >= 1 for e in rig.bots.entities())
    assert grips > 200 and rig.bots.broken > 10  # connections really formed and broke


def test_the_camera_sees_lit_sectors_of_others_within_half_a_metre():
    from swarmenv.sensing.camera import camera

    spec = SBotSpec()
    pos = np.array([[[1.0, 1.0], [1.3, 1.0], [2.0, 1.0]]])
    angle = np.array([[0.0, math.pi / 2, 0.0]])
    leds = np.zeros((1, 3, 8), dtype=np.int8)
    leds[0, 1, 2] = 2  # robot 1's sector 2 (its left, i.e. world −x, facing robot 0): green
    leds[0, 2, :] = 1  # robot 2 is lit all round but 1 m away
    leds[0, 0, :] = 3  # robot 0's own LEDs are never in its own view
    view = camera(pos, angle, leds, spec.radius, k=4)
    seen = view[0, 0]
    assert seen[0, 0] == 1 and seen[1:, 0].sum() == 0  # only one lit sector in view
    assert seen[0, 1] == pytest.approx(0.3 - spec.radius)
    assert seen[0, 2] == pytest.approx(0.0, abs=1e-9) and seen[0, 3] == 2
    # robot 1 (facing +y) sees robot 0's blue sectors, the nearest straight to its left
    assert view[0, 1, 0, 3] == 3 and view[0, 1, 0, 2] == pytest.approx(math.pi / 2)
    assert view[0, 1, :, 1].max() <= 0.5
    noisy = [camera(pos, angle, leds, spec.radius, noise=0.05, rng=np.random.default_rng(3))
             for _ in range(2)]
    np.testing.assert_array_equal(noisy[0], noisy[1])
    with pytest.raises(ValueError, match="seeded rng"):
        camera(pos, angle, leds, spec.radius, noise=0.05)
    assert not camera(pos, angle, leds, spec.radius, k=0).size  # k = 0: nothing to report


def _camera_reference(pos, angle, leds, radius, view, k):
    """The camera, slowly: every robot against every sector, one at a time, in the camera's
    arithmetic (so the same bits, exact ties in range included)."""
    b, n = pos.shape[:2]
    out = np.zeros((b, n, k, 4))
    for w in range(b):
        for i in range(n):
            seen = []
            for j in range(n):
                for s in range(8):
                    a = angle[w, j] + s * (math.pi / 4)
                    rx = pos[w, j, 0] + radius * math.cos(a) - pos[w, i, 0]
                    ry = pos[w, j, 1] + radius * math.sin(a) - pos[w, i, 1]
                    d = math.sqrt(rx * rx + ry * ry)
                    if j != i and leds[w, j, s] > 0 and d <= view:
                        seen.append((d, j * 8 + s, rx, ry, leds[w, j, s]))
            for e, (d, _, rx, ry, c) in enumerate(sorted(seen, key=lambda x: x[:2])[:k]):
                bearing = (math.atan2(ry, rx) - angle[w, i] + math.pi) % (2 * math.pi) - math.pi
                out[w, i, e] = (1.0, d, bearing, c)
    return out


@pytest.mark.parametrize("layout", ["random", "lattice", "sparse"])
def test_the_camera_reads_what_comparing_every_robot_with_every_sector_reads(layout: str):
    """The camera's grid finds every lit sector in view, and keeps the closest in order: the
    same readings bit for bit as the slow reference (ties in range included), crowded (k
    binds), on a lattice (many equal ranges) and spread far apart (the grid coarsens)."""
    from swarmenv.sensing.camera import camera

    rng = np.random.default_rng(4)
    n = 90
    if layout == "lattice":
        xy = np.stack(np.meshgrid(np.arange(10), np.arange(9)), -1).reshape(-1, 2) * 0.12
        pos, angle = np.stack([xy, xy + 0.3]).astype(float), np.zeros((2, n))
    else:
        spread = 1.5 if layout == "random" else 400.0
        pos, angle = rng.uniform(0, spread, (2, n, 2)), rng.uniform(-math.pi, math.pi, (2, n))
        if layout == "sparse":
            pos[:, :30] = rng.uniform(0, 0.8, (2, 30, 2))  # a crowd far from the rest
    leds = (rng.integers(0, 4, (2, n, 8)) * (rng.random((2, n, 8)) < 0.7)).astype(np.int8)
    r = SBotSpec().radius
    view = camera(pos, angle, leds, r, 0.5, 16)
    np.testing.assert_array_equal(view, _camera_reference(pos, angle, leds, r, 0.5, 16))
    if layout != "sparse":
        assert (view[..., 0].sum(-1) == 16).mean() > 0.3  # crowded enough for k to bind
    noisy = camera(pos[:1], angle[:1], leds[:1], r, 0.5, 16, 0.05, np.random.default_rng(1))
    z = np.random.default_rng(1).standard_normal((2, 1, n, 16))
    seen = view[:1, ..., 0] > 0
    np.testing.assert_array_equal(noisy[..., 1], np.where(seen, view[:1, ..., 1] * (1.0 + 0.05 * z[0]), 0))
    np.testing.assert_array_equal(noisy[..., 2], np.where(seen, view[:1, ..., 2] + 0.05 * z[1], 0))


def test_messages_take_five_bits_a_symbol_at_the_bandwidth_and_die_with_the_link():
    from swarmenv.sim.messaging import Links

    slow, fast = Links(3, bandwidth=0.8), Links(3, bandwidth=None)
    for links in (slow, fast):
        links.send(0, 1, [5, 17, 31])
    t = 0.0
    while slow.pending(0):
        slow.step(0.1, [(1, 0)])
        t += 0.1
    assert t == pytest.approx(3 * 5 / 0.8, abs=0.1)  # 18.75 s for three symbols
    assert slow.receive(1) == [(0, 5), (0, 17), (0, 31)] and slow.receive(1) == []
    assert fast.step(0.1, [(0, 1)]) == 3 and fast.receive(1) == [(0, 5), (0, 17), (0, 31)]
    slow.send(1, 2, [1, 2])
    slow.step(5.0, [(1, 2)])  # 4 bits of the first symbol... then the link breaks
    slow.step(0.1, [])
    assert slow.pending(1) == 0 and slow.receive(2) == []
    # the grips themselves name the connections: robot 2 grips 0, so 0 -> 2 and 2 -> 0 are linked
    grips = np.array([-1, -1, 0])
    for src, dst, kept in ((0, 2, True), (2, 0, True), (0, 1, False)):
        links = Links(3, bandwidth=None)
        links.send(src, dst, [7])
        assert links.step(0.1, grips) == int(kept) and links.receive(dst) == ([(src, 7)] if kept else [])
    with pytest.raises(ValueError, match=r"0\.\.31"):
        slow.send(0, 1, [32])
    with pytest.raises(ValueError, match="bandwidth"):
        Links(2, bandwidth=0.0)


def test_the_camera_cache_gives_the_readings_computed_afresh_while_robots_move_and_stand():
    """Step after step some robots stand, some creep, some jump far (out of a neighbour's view,
    or into it), LEDs change: the cached camera reads exactly what it reads without a cache,
    and it reuses the readings of robots round which nothing moved."""
    from swarmenv.sensing.camera import CameraCache, camera

    rng = np.random.default_rng(8)
    b, n = 2, 150
    pos, angle = rng.uniform(0, 3, (b, n, 2)), rng.uniform(-math.pi, math.pi, (b, n))
    leds = (rng.integers(0, 4, (b, n, 8)) * (rng.random((b, n, 8)) < 0.7)).astype(np.int8)
    r = SBotSpec().radius
    cache = CameraCache()
    for step in range(40):
        view = camera(pos, angle, leds, r, 0.5, 16, cache=cache)
        np.testing.assert_array_equal(view, camera(pos, angle, leds, r, 0.5, 16))
        with pytest.raises(ValueError):
            view[0, 0, 0, 0] = 2.0  # the cache's own copy: read-only
        creep = rng.random((b, n)) < 0.01
        pos[creep] += rng.normal(0, 0.01, (creep.sum(), 2))
        angle[rng.random((b, n)) < 0.01] += 0.1
        jump = rng.random((b, n)) < 0.003  # far off, or back into the crowd
        pos[jump] = np.where(rng.random((jump.sum(), 1)) < 0.5, rng.uniform(5, 6, (jump.sum(), 2)),
                             rng.uniform(0, 3, (jump.sum(), 2)))
        leds[rng.random((b, n, 8)) < 0.001] = rng.integers(0, 4)
        if step == 20:
            pos[0, 0] = pos[0, 1] + 0.2  # into a neighbour's view from anywhere
    assert cache.reused > 0.1 * 40 * b * n
    moved = camera(pos[:1], angle[:1], leds[:1], r, 0.5, 16, cache=cache)  # other worlds: afresh
    np.testing.assert_array_equal(moved, camera(pos[:1], angle[:1], leds[:1], r, 0.5, 16))


def test_the_newest_gripper_of_each_robot_is_the_last_grip_still_closed_on_it():
    """Robots 2, 1 and 3 grip robot 0 in that order: its newest gripper is the last of them
    still gripping, as the grips open again."""
    reach = 2 * SPEC.radius + SPEC.grip_reach  # centre to centre with the tip on the ring
    around = [(1.0 + reach * math.cos(a), 1.0 + reach * math.sin(a), a + math.pi)
              for a in (math.pi, math.pi / 2, -math.pi / 2)]
    rig = Rig([(1.0, 1.0, 0.0), *around])
    for i in (2, 1, 3):
        assert rig.grip(i) == 0
    assert rig.bots.newest_gripper().tolist() == [3, -1, -1, -1]
    for gone, newest in ((3, 1), (1, 2), (2, -1)):
        rig.bots.release(gone)
        assert rig.bots.newest_gripper().tolist() == [newest, -1, -1, -1]


def test_a_gripper_closes_on_the_nearest_ring_of_a_robot_in_play():
    """The compiled search for the ring nearest the tip is numpy's argmin of the gaps, robots
    gone and the gripping robot itself left out; a tie goes to the lower index."""
    from swarmenv.sim.sbot import _nearest_ring

    rng = np.random.default_rng(4)
    for _ in range(200):
        n = int(rng.integers(2, 30))
        pos = rng.uniform(0.0, 1.0, (n, 2))
        pos[rng.integers(0, n)] = pos[rng.integers(0, n)]  # a tie now and then
        gone = rng.random(n) < 0.2
        me = int(rng.integers(0, n))
        tip = rng.uniform(0.0, 1.0, 2)
        gap = np.linalg.norm(pos - tip, axis=-1) - SPEC.radius
        gap[me] = np.inf
        gap[gone] = np.inf
        j, got = _nearest_ring(pos, float(tip[0]), float(tip[1]), SPEC.radius, me, gone)
        if np.isinf(gap).all():
            assert j == -1
        else:
            assert (j, got) == (int(np.argmin(gap)), gap.min())
