"""The compiled walks (swarmenv.swarmorph.fast) against the Python interpreter, and the state views."""

from __future__ import annotations

import collections

import numpy as np
import pytest

import swarmenv
from swarmenv.swarmorph import load_script
from swarmenv.swarmorph.fast import OP_OTHER, OP_PHOTOTAXIS, OP_RANDOM_WALK, OP_SENT
from swarmenv.swarmorph.interpreter import ScriptController
from swarmenv.swarmorph.program import Program
from swarmenv.swarmorph.state import OP, RobotStore, RobotView
from swarmenv.terrain.scenario import ARENAS


def _actions(arena: str, robots: int, steps: int, compiled: bool, seed: int):
    """Every action of a seeded three-task run, and what the kernel took: counts of
    (instruction kind, stepped by the kernel) over all robot-steps."""
    env = swarmenv.batched_env(ARENAS[arena], robots=robots, lifetime=steps)
    obs = env.reset(seed=seed)
    ctl = ScriptController(env.config, load_script("three-task"), seed=seed, compiled=compiled)
    took: collections.Counter = collections.Counter()
    inner = ctl._compiled_steps

    def counted(o, out):
        op = ctl.store.ints[..., OP].copy()
        handled = inner(o, out)
        took.update(zip(op.ravel().tolist(), handled.ravel().tolist(), strict=True))
        return handled

    ctl._compiled_steps = counted
    actions = []
    for _ in range(steps):
        actions.append(ctl.act(obs))
        obs, *_ = env.step(actions[-1])
    return np.array(actions), took


@pytest.mark.parametrize(("arena", "robots", "steps"), [("basic", 4, 3000), ("scalable", 40, 600)])
def test_the_compiled_walks_emit_the_python_interpreters_actions_bit_for_bit(arena, robots, steps):
    fast, took = _actions(arena, robots, steps, compiled=True, seed=2)
    slow, none = _actions(arena, robots, steps, compiled=False, seed=2)
    assert not none  # the reference never ran the kernel
    np.testing.assert_array_equal(fast, slow)
    assert took[(OP_PHOTOTAXIS, True)] > 0.3 * robots * steps
    if arena == "basic":  # the run hands robots over both ways, in every kind of instruction
        assert took[(OP_PHOTOTAXIS, False)] > 0 and took[(OP_RANDOM_WALK, True)] > 0
        assert took[(OP_RANDOM_WALK, False)] > 0 and took[(OP_SENT, False)] > 0
        assert took[(OP_SENT, True)] > 0 and not took[(OP_OTHER, True)]


def test_the_views_read_and_write_the_store():
    store = RobotStore(2, 3, blue=3)
    fresh = RobotStore(2, 3, blue=3)
    robot = RobotView(store, 1, 2, Program(), [])
    assert robot.rule_id is None and robot.fresh and robot.unseen == 1e9 and robot.ts.side == 1.0
    robot.rule_id, robot.gripper = 7, True
    robot.flags.add("hole-detected")
    robot.ts.mode, robot.ts.phase, robot.ts.flag = "edge", "measure", "object-detected"
    robot.ts.floor[:] = True
    robot.leds[2] = 1
    assert robot.rule_id == 7 and robot.gripper and robot.flags == {"hole-detected"}
    assert "hole-detected" in robot.flags and "object-detected" not in robot.flags
    assert (robot.ts.mode, robot.ts.phase, robot.ts.flag) == ("edge", "measure", "object-detected")
    assert store.ground[1, 2, :4].all() and store.leds[1, 2, 2] == 1
    for name in ("floats", "ints", "leds", "ground"):  # the other robots' rows are untouched
        np.testing.assert_array_equal(getattr(store, name)[0], getattr(fresh, name)[0])
        np.testing.assert_array_equal(getattr(store, name)[1, :2], getattr(fresh, name)[1, :2])
    robot.rule_id = 0
    assert robot.rule_id == 0  # rule 0 is a rule, not none
    robot.reset_walk()
    assert robot.ts.mode == "go" and robot.ts.side == 1.0 and not store.ground[1, 2].any()
    assert robot.flags == {"hole-detected"} and robot.rule_id == 0  # the robot's own state stays
    robot.flags.clear()
    assert robot.flags == set() and len(robot.flags) == 0
    store.ints[1, 2, OP] = OP_PHOTOTAXIS
    robot.pc = 3  # moved by hand: the kernel leaves it to Python until Python has stepped it
    assert robot.pc == 3 and store.ints[1, 2, OP] == OP_OTHER
    store.ints[1, 2, OP] = OP_PHOTOTAXIS
    robot.code = [("jump", 0)]
    assert store.ints[1, 2, OP] == OP_OTHER


def test_the_kernel_steps_random_robots_as_python_does_or_leaves_them_untouched():
    """Random free robots in every walk state, and robots in ``OpenConnSlot()``,
    ``ReceiveRuleID()``, ``Connect()``, ``Retreat()``, ``Retreat(3s)``, ``SendRuleID()`` or
    ``Notify()`` with random connections, on random readings: each step the kernel takes
    gives Python's action and state; the rest it leaves as they were."""
    from swarmenv.sim.ground import LEFT_BAR, REFLECTIVE, RIGHT_BAR
    from swarmenv.swarmorph import parse
    from swarmenv.swarmorph import state as S

    n = 400
    env = swarmenv.batched_env(ARENAS["scalable"], robots=n, lifetime=10)
    cfg = env.config
    rng = np.random.default_rng(12)
    kinds = ["Phototaxis();", "RandomWalk();", "Phototaxis();", "OpenConnSlot(back);", "ReceiveRuleID();",
             "Connect();", "Retreat();"]
    scripts = [parse(kinds[i % 6] if i % 13 else kinds[6] if i % 26 else "Retreat(3s);") for i in range(n)]
    sends = np.nonzero((np.arange(n) % 6 == 4) & (np.arange(n) % 4 == 0))[0]  # a message on its way
    for i in sends:  # in place of some ReceiveRuleID()
        scripts[i] = parse("SendRuleID(2);" if i % 8 == 0 else "Notify();")
    waiting = np.arange(n) % 6 >= 3
    ctl = ScriptController(cfg, scripts, seed=3)
    ctl.reset(1)
    st = ctl.store
    modes = [S.MODES.index(m) for m in ("go", "edge", "hole", "wait", "entity", "object", "giveway")]
    st.ints[..., S.W_MODE] = rng.choice(modes, (1, n))
    phases = ("turn", "seek", "measure", "back", "face", "away", "rest")
    st.ints[..., S.W_PHASE] = rng.choice([S.PHASES.index(p) for p in phases], (1, n))
    placing = st.ints[0, :, S.W_MODE] == S.MODES.index("object")  # behind an object, in its steps
    scan = np.random.default_rng(15)  # (its own draws: the others' set-up stays as it was)
    scan_phases = [S.PHASES.index(p) for p in ("face", "left", "right", "centre", "out", "in")]
    st.ints[0, placing, S.W_PHASE] = scan.choice(scan_phases, placing.sum())
    st.floats[..., S.W_BUMPS] = scan.choice([0.0, 1.0], (1, n))  # once turned back: next, it gives way
    st.ints[..., S.W_CODE] = rng.choice([LEFT_BAR, RIGHT_BAR], (1, n))
    st.ints[..., S.W_FLAG] = rng.integers(1, len(S.WAIT_FLAGS), (1, n))
    for field in (S.FRESH, S.W_OVER_HOLE, S.W_SET_OFF, S.W_ARMED, S.GRIPPER):
        st.ints[..., field] = rng.random((1, n)) < 0.5
    st.floats[..., S.W_SIDE] = rng.choice([-1.0, 1.0], (1, n))
    for field in (S.W_DIST, S.W_GOAL, S.W_SEEN):
        st.floats[..., field] = rng.uniform(-0.1, 0.3, (1, n))
    for field, top in ((S.W_WAITED, 35.0), (S.W_PAUSED, 35.0), (S.W_TIME, 70.0), (S.LEG, 3.0),
                       (S.W_JAM, 16.0)):
        st.floats[..., field] = rng.uniform(-1.0, top, (1, n))
    for field in (S.W_CALM, S.W_IGNORE, S.SHY, S.TURN, S.W_TURN):
        st.floats[..., field] = np.where(rng.random((1, n)) < 0.5, 0.0, rng.uniform(-1.0, 1.0, (1, n)))
    st.ground[:] = rng.random(st.ground.shape) < 0.5
    obs = np.zeros((1, n, cfg.obs_size))
    obs[..., 0:4] = rng.choice([0, 0, 0, 1, 2, 3, 4, 5], (1, n, 4))  # ground codes, floor most
    light = rng.uniform(-np.pi, np.pi, (1, n))
    obs[..., 4], obs[..., 5] = np.cos(light), np.sin(light)
    obs[..., 6:14] = np.where(rng.random((1, n, 8)) < 0.7, 0.0, rng.random((1, n, 8)))
    k = cfg.camera_seen
    cam = obs[..., 14:14 + 4 * k].reshape(1, n, k, 4)
    cam[..., 0] = rng.random((1, n, k)) < 0.1
    cam[..., 1] = cam[..., 0] * rng.uniform(0.06, 0.6, (1, n, k))
    cam[..., 2] = cam[..., 0] * rng.uniform(-np.pi, np.pi, (1, n, k))
    cam[..., 3] = cam[..., 0] * rng.choice([1, 3, 3, 3, 2], (1, n, k))  # green rarely
    obs[..., 19 + 4 * k] = rng.random((1, n)) < 0.2  # an object ahead
    # the waiting robots: connections, symbols arriving, a count of grippers, notes, an inbox
    grip = 14 + 4 * k
    w = np.nonzero(waiting)[0]
    obs[0, w, grip] = rng.random(len(w)) < 0.5
    obs[0, w, grip + 1] = rng.choice([0, 0, 1, 2], len(w))
    obs[0, w, grip + 2] = np.where(rng.random(len(w)) < 0.2, rng.integers(1, 9, len(w)), 0)
    obs[0, w, grip + 3] = rng.random(len(w)) < 0.2
    st.ints[0, w, S.FRESH] = rng.random(len(w)) < 0.2
    st.ints[0, w, S.COUNT] = rng.choice([0, 1, 2], len(w))
    st.ints[0, w, S.NOTES] = rng.choice([0, 0, 0, 1], len(w))
    st.floats[0, w, S.W_GOAL] = np.where(rng.random(len(w)) < 0.2, 0.0, rng.uniform(0, 200, len(w)))
    st.floats[0, w, S.W_TIME] = rng.uniform(0, 220, len(w))
    st.floats[0, w, S.TIMER] = rng.uniform(290, 310, len(w))  # about hold_patience: some let go
    e = np.nonzero(np.arange(n) % 6 == 2)[0]  # Phototaxis() in an entity, some of them
    obs[0, e, grip] = rng.random(len(e)) < 0.4
    obs[0, e, grip + 1] = rng.choice([0, 0, 1], len(e))
    obs[0, e, grip + 3] = rng.random(len(e)) < 0.3
    st.ints[0, e, S.NOTES] = rng.random(len(e)) < 0.3
    near = rng.random(len(e)) < 0.5  # an LED at my gripper's tip: the gripped robot's
    cam[0, e[near], 0, 0] = 1.0
    cam[0, e[near], 0, 1] = cfg.bot.radius + cfg.bot.grip_reach + rng.uniform(-0.03, 0.03, near.sum())
    cam[0, e[near], 0, 2] = rng.uniform(-0.3, 0.3, near.sum())
    cam[0, e[near], 0, 3] = rng.choice([1, 3], near.sum())
    r = np.nonzero(np.arange(n) % 13 == 0)[0]  # Retreat(): most within its time limit
    st.floats[0, r, S.W_TIME] = rng.uniform(0, 25, len(r))
    timed = r[r % 26 == 0]  # Retreat(3s)
    st.floats[0, timed, S.W_TIME] = rng.uniform(0, 4, len(timed))
    c = np.nonzero(np.arange(n) % 6 == 5)[0]  # Connect(): mostly unconnected, on its way
    obs[0, c, grip] = rng.random(len(c)) < 0.2
    st.floats[0, c, S.UNSEEN] = rng.uniform(0, 25, len(c))
    st.floats[0, c, S.TIMER] = rng.uniform(0, 55, len(c))
    st.ints[0, c, S.COUNT] = rng.choice([0, 1], len(c))
    for i in w[rng.random(len(w)) < 0.2]:
        ctl.robots[0][i].inbox[:] = [5]
        st.inbox[0, i] = 1
    walkers = np.nonzero((np.arange(n) % 6 == 1) & (np.arange(n) % 5 == 0))[0]
    tied = np.random.default_rng(14)  # random walks gripping or gripped: the walk is the same
    obs[0, walkers, grip] = tied.random(len(walkers)) < 0.5
    obs[0, walkers, grip + 1] = tied.choice([0, 1], len(walkers))
    sent = np.random.default_rng(13)  # its own draws: the others' set-up stays as it was
    for i in sends:  # queued or not yet, its last bits still going or through
        robot = ctl.robots[0][i]
        robot.fresh = sent.random() < 0.2
        robot.queue = [2] if sent.random() < 0.2 else []
        robot._n[S.OP] = ctl._op(robot)
        obs[0, i, grip + 4] = sent.choice([0, 1, 3])
    leg_over = rng.random(n) < 0.3  # a leg of the walk over, no turn left: the next is drawn
    st.floats[0, leg_over, S.LEG] = 0.0
    st.floats[0, leg_over, S.TURN] = 0.0
    clear = leg_over & (rng.random(n) < 0.5)  # ... on open floor, nothing in view
    obs[0, clear, 0:4], obs[0, clear, 6:14], obs[0, clear, 19 + 4 * k] = 0.0, 0.0, 0.0
    cam[0, clear] = 0.0
    # random walks on the reflective band, some with robots in the way off it
    band = (np.arange(n) % 6 == 1) & (np.arange(n) % 13 != 0) & (rng.random(n) < 0.5)
    obs[0, band, 0:4] = REFLECTIVE
    st.ints[0, band, S.W_MODE] = S.MODES.index("go")
    for i in np.nonzero(band)[0][::2]:  # the way off, and along it to the left, blocked
        sector = round(np.angle(-np.exp(1j * light[0, i])) / (np.pi / 4)) % 8
        obs[0, i, 6:14] = 0.0
        obs[0, i, [6 + sector, 6 + (sector + 2) % 8]] = 0.9
    held = np.nonzero((np.arange(n) % 6 == 0) & (np.arange(n) % 13 != 0))[0][:12]
    # Phototaxis() held up by a robot in front for about jam_time: half of them give way
    st.ints[0, held, S.W_MODE], st.floats[0, held, S.W_JAM] = S.MODES.index("go"), 14.95
    st.floats[0, held, S.W_CALM], st.floats[0, held, S.W_IGNORE] = 1.0, 1.0
    st.ground[0, held] = False
    obs[0, held, 0:4], obs[0, held, 6:14], obs[0, held, 19 + 4 * k] = 0.0, 0.0, 0.0
    obs[0, held, 6] = 0.9
    cam[0, held] = 0.0
    cam[0, held[::2], 0] = 1.0, 0.2, 0.1, 3.0  # a blue LED 0.2 m ahead: a robot
    before = {a: getattr(st, a).copy() for a in ("floats", "ints", "leds", "ground")}
    fast = np.zeros((1, n, 14))
    fast[..., 11:13] = -1.0
    handled = ctl._compiled_steps(obs, fast)[0]
    after = {a: getattr(st, a).copy() for a in before}
    for a, v in before.items():
        getattr(st, a)[:] = v
    slow = np.array([ctl._step(ctl.robots[0][i], obs[0, i], ctl.rngs[0], 0) for i in range(n)])
    assert 0.25 < handled.mean() < 0.95  # both ways, often
    np.testing.assert_array_equal(fast[0, handled], slow[handled])
    for a in before:
        np.testing.assert_array_equal(after[a][0, handled], getattr(st, a)[0, handled])
        np.testing.assert_array_equal(after[a][0, ~handled], before[a][0, ~handled])
    mode = before["ints"][0, :, S.W_MODE]
    assert 0.1 < handled[waiting].mean() < 0.9
    assert 0.1 < handled[np.arange(n) % 6 == 5].mean() < 0.9  # Connect()
    assert 0.1 < handled[np.arange(n) % 13 == 0].mean() < 0.9  # Retreat()
    assert 0.1 < handled[timed].mean() < 0.9  # Retreat(3s)
    assert 0.1 < handled[sends].mean() < 0.9  # SendRuleID(), Notify()
    tied_up = walkers[(obs[0, walkers, grip] > 0) | (obs[0, walkers, grip + 1] > 0)]
    assert handled[tied_up].mean() > 0.2
    assert 0.3 < handled[band].mean()  # the kernel glides them off (or along) the band
    drew = after["ints"][0, :, S.DRAWS] > before["ints"][0, :, S.DRAWS]
    assert drew[handled].sum() >= 5  # new legs, of random walks and of Connect()'s wandering
    entity = np.zeros(n, dtype=bool)
    entity[e] = (obs[0, e, grip] > 0) | (obs[0, e, grip + 1] > 0)
    assert handled[entity].mean() > 0.1 and not handled[entity].all()
    gave_way = handled & (after["ints"][0, :, S.W_MODE] == S.MODES.index("giveway"))
    for m in ("edge", "go"):  # robots ahead along the edge, or holding it up: it gives way (draws)
        assert (gave_way & (mode == S.MODES.index(m))).any(), m
    for p in scan_phases:  # placing itself behind an object, every step of it
        assert handled[placing & (before["ints"][0, :, S.W_PHASE] == p)].any(), S.PHASES[p]
    assert not handled[placing].all()  # ... and the object met, its flag set: Python's
    for m in ("go", "edge", "hole", "wait", "entity", "object", "giveway"):  # every mode the kernel takes
        assert handled[mode == S.MODES.index(m)].any(), m
