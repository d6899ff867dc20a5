"""The compiled walks (swarmenv.swarmorph.fast) against the Python interpreter, and the state views."""

from __future__ import annotations

import collections

import numpy as np
import pytest

import swarmenv
from swarmenv.swarmorph import load_script
from swarmenv.swarmorph.fast import OP_OTHER, OP_PHOTOTAXIS, OP_RANDOM_WALK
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
        assert took[(OP_RANDOM_WALK, False)] > 0 and took[(OP_OTHER, False)] > 0
        assert not took[(OP_OTHER, True)]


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
