"""The assembly env: conformance, seeding over many steps, grips and messages through the actions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, render_test
from pettingzoo.utils.conversions import parallel_to_aec

import swarmenv
from swarmenv.envs.assembly.env import ACTION_HIGH, ACTION_LOW


@pytest.mark.parametrize("config", [{"robots": 6}, {"robots": 4, "bandwidth": None, "camera_noise": 0.05}])
def test_parallel_api(config):
    env = swarmenv.parallel_env("assembly", lifetime=40, **config)
    parallel_api_test(env, num_cycles=60)


def test_render_through_aec():
    render_test(lambda render_mode=None: parallel_to_aec(
        swarmenv.parallel_env("assembly", robots=4, lifetime=5, render_mode=render_mode)))


def _rollout(seed: int, steps: int = 200):
    env = swarmenv.parallel_env("assembly", robots=6, camera_noise=0.05, lifetime=300)
    rng = np.random.default_rng(1)
    obs, _ = env.reset(seed=seed)
    trace = [np.stack(list(obs.values()))]
    for _ in range(steps):
        act = {a: rng.uniform(ACTION_LOW, ACTION_HIGH) for a in env.agents}
        obs, _, _, _, info = env.step(act)
        trace.append(np.concatenate([np.stack(list(obs.values())).ravel(), [info["robot_0"]["connections"]]]))
    return trace, env.core.graph()


def test_same_seed_same_200_steps_with_random_grips_and_noise():
    (a, ga), (b, gb), (c, _) = _rollout(3), _rollout(3), _rollout(4)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert ga == gb
    assert any(not np.array_equal(x, y) for x, y in zip(a, c, strict=False))


def test_robots_start_around_the_patch_facing_it():
    env = swarmenv.batched_env("assembly", n_worlds=3, robots=8)
    env.reset(seed=0)
    core = env.core
    centre = env.config.arena / 2
    d = np.linalg.norm(core.pos - centre, axis=-1)
    assert ((d >= 0.35) & (d <= 0.8)).all()
    to_patch = np.arctan2(centre - core.pos[..., 1], centre - core.pos[..., 0])
    off = np.abs(np.angle(np.exp(1j * (core.angle - to_patch))))
    assert np.median(off) < 0.3


def test_grip_and_symbol_through_the_actions():
    env = swarmenv.batched_env("assembly", robots=2, bandwidth=None)
    env.reset(seed=0)
    core = env.core
    spec = env.config.bot
    c = env.config.arena / 2
    # robot 1 right behind robot 0, both facing +x
    xy = np.array([[[c + 0.5, c], [c + 0.5 - 2 * spec.radius - spec.grip_reach - 0.002, c]]])
    core.io.place(xy, np.zeros((1, 2)), np.zeros((1, 0, 2)), np.zeros((1, 0)))
    core._pull()
    act = np.zeros((1, 2, 13))
    act[..., 11:13] = -1
    act[0, 1, 2] = 1.0  # robot 1 closes its gripper
    act[0, 0, 3 + 4] = 2  # robot 0 lights its back sector green
    obs, *_, info = env.step(act)
    assert core.graph() == [[1, 0, "back"]] and info["connections"][0] == 1 and info["entities"][0] == 1
    k = env.config.camera_seen
    grip_at = 4 + 2 + 8 + 4 * k
    assert obs[0, 1, grip_at] == 1 and obs[0, 0, grip_at + 1] == 1  # gripping / gripped by one
    cam = obs[0, 1, 14:14 + 4 * k].reshape(k, 4)
    assert cam[0, 0] == 1 and cam[0, 3] == 2 and abs(cam[0, 2]) < 0.1  # the green slot, dead ahead
    act[0, 0, 11] = 7  # robot 0 sends rule 7 to the robot that gripped it
    obs, *_ = env.step(act)
    assert obs[0, 1, grip_at + 2] == 8  # received from the robot it grips: 7 + 1
    act[0, 0, 11] = -1
    act[0, 1, 2] = 0.0  # open
    obs, *_, info = env.step(act)
    assert core.graph() == [] and obs[0, 0, grip_at + 1] == 0 and info["entities"][0] == 0


def test_ground_sensors_see_the_patch_and_bad_actions_are_refused():
    env = swarmenv.batched_env("assembly", robots=2)
    env.reset(seed=1)
    core = env.core
    c = env.config.arena / 2
    core.io.place(np.array([[[c, c], [c + 0.5, c]]]), np.array([[0.0, math.pi]]), np.zeros((1, 0, 2)),
                  np.zeros((1, 0)))
    core._pull()
    obs = core.observe()
    assert obs[0, 0, :4].tolist() == [1, 1, 1, 1] and obs[0, 1, :4].tolist() == [0, 0, 0, 0]
    with pytest.raises(ValueError, match="action 0 of world 0 robot 1"):
        env.step(np.array([[[0.0] * 13, [np.nan] + [0.0] * 12]]))
    with pytest.raises(TypeError, match="unknown assembly config key"):
        swarmenv.parallel_env("assembly", robotz=3)


def test_proximity_cones_see_robots_and_walls_within_range():
    env = swarmenv.batched_env("assembly", robots=3)
    env.reset(seed=2)
    core, r = env.core, env.config.bot.radius
    wall = 0.05  # the walls' surfaces lie their thickness inside the arena's edges
    # robot 0 faces +x with robot 1 5 cm ahead and the wall 5 cm behind it; robot 2 touches
    # robot 1 at a bearing of 70° from robot 1's front
    x0, x1 = wall + r + 0.05, wall + 3 * r + 0.1
    at70 = (x1 + 2 * r * math.cos(math.radians(70)), 1.0 + 2 * r * math.sin(math.radians(70)))
    core.io.place(np.array([[[x0, 1.0], [x1, 1.0], at70]]), np.zeros((1, 3)),
                  np.zeros((1, 0, 2)), np.zeros((1, 0)))
    core._pull()
    prox = core.observe()[0, :, 6:14]
    reach = env.config.proximity_range
    assert prox[0, 0] == pytest.approx(1 - 0.05 / reach, abs=1e-6)  # ahead: the robot
    assert prox[0, 4] == pytest.approx(1 - 0.05 / reach, abs=1e-6)  # behind: the wall
    slant = (r + 0.05) / math.cos(math.radians(22.5)) - r  # along the edges of the cones beside it
    np.testing.assert_allclose(prox[0, [3, 5]], 1 - slant / reach, atol=1e-6)
    assert prox[0, [2, 6, 7]].tolist() == [0] * 3  # nothing else to the sides within 0.15 m
    gap2 = math.dist(at70, (x0, 1.0)) - 2 * r  # robot 2, its closest point 28° to the left
    assert prox[0, 1] == pytest.approx(1 - gap2 / reach, abs=1e-6)
    # robot 2's body overlaps robot 1's cones at 45° and 90°; robot 1 sees robot 0 behind it
    assert prox[1, 2] == pytest.approx(1.0, abs=1e-6) and prox[1, 1] > 0.9 and prox[1, 0] == 0
    assert prox[1, 4] == pytest.approx(1 - 0.05 / reach, abs=1e-6)


def test_actions_are_taken_apart_as_clip_and_rint_of_each_part_and_idle_robots_do_nothing():
    from swarmenv.envs.assembly.actions import split_actions
    from swarmenv.envs.terrain.core import TerrainCore

    rng = np.random.default_rng(3)
    idle_action = TerrainCore.idle_action
    for _ in range(50):
        b, r = rng.integers(1, 4), rng.integers(1, 12)
        act = rng.normal(0.0, 2.0, (b, r, 14))
        # halves round to even, out of range clips
        act[..., 3:13] = rng.choice([-1.5, -0.5, 0.5, 1.5, 2.5, 3.5, 31.5, 40.0], (b, r, 10))
        idle = rng.random((b, r)) < 0.3 if rng.random() < 0.5 else None
        want = act.copy()
        if idle is not None:
            want[idle] = idle_action
        got = split_actions(act, idle, idle_action)
        np.testing.assert_array_equal(got.raw, want)
        np.testing.assert_array_equal(got.wheels, np.clip(want[..., 0:2], -1, 1))
        np.testing.assert_array_equal(got.grip, want[..., 2] > 0.5)
        np.testing.assert_array_equal(got.leds, np.clip(np.rint(want[..., 3:11]), 0, 3).astype(np.int8))
        np.testing.assert_array_equal(got.to_child, np.clip(np.rint(want[..., 11]), -1, 31))
        np.testing.assert_array_equal(got.to_parent, np.clip(np.rint(want[..., 12]), -1, 31))
    act = np.zeros((2, 3, 14))
    act[1, 1, 7], act[1, 2, 5] = np.inf, np.nan
    with pytest.raises(ValueError, match="action 7 of world 1 robot 1 is inf"):
        split_actions(act, None, idle_action)
    idle = np.zeros((2, 3), dtype=bool)
    idle[1, 1] = True  # an ignored robot's action is never read
    with pytest.raises(ValueError, match="action 5 of world 1 robot 2 is nan"):
        split_actions(act, idle, idle_action)
