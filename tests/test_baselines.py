"""Baselines over whole lifetimes on every level: how they rank, what they build, and seeding."""

from __future__ import annotations

import numpy as np
import pytest

import swarmenv
from swarmenv.controllers import Reactive, make_baseline, run_lifetimes
from swarmenv.envs.construction.blocks import square_gap
from swarmenv.envs.construction.schema import SIDES, TYPES, side_of

WEIGHTS = np.array([0.3, 0.6, 1.0])


def lifetimes(task: str, name: str, seeds: list[int], morphology="3", **config):
    """Whole lifetimes of one baseline on the given layout seeds; the env and the rollout."""
    env = swarmenv.batched_env(f"construction-{task}", n_worlds=len(seeds), morphology=morphology,
                               **config)
    res = run_lifetimes(env, make_baseline(name, env.morphology, seed=0), seed=seeds)
    assert env.core.t == env.config.lifetime
    return env, res


def test_level1_reactive_beats_forward_on_the_same_layouts():
    seeds = list(range(1, 11))
    _, forward = lifetimes("level1", "forward", seeds)
    _, reactive = lifetimes("level1", "reactive", seeds)
    assert forward.fitness.mean() > 0.1  # forward is strong on level 1...
    assert reactive.fitness.mean() > forward.fitness.mean() + 0.05  # ...turning to blocks more so
    for res in (forward, reactive):  # level 1 has only A blocks
        np.testing.assert_allclose(res.fitness, res.counts[:, 0] / 15)


def _touching_zone_pairs(core, b: int):
    """Pairs of blocks in zones of world ``b`` that touch (edge gap 0)."""
    z = np.nonzero(core.block_state[b] == 2)[0]
    xy, angle = core.block_xy[b], core.block_angle[b]
    return [(i, j) for i in z for j in z if i < j
            and square_gap(xy[i], angle[i], xy[j], angle[j], core.config.block_size) < 1e-6]


@pytest.mark.parametrize("level", ["level2", "level3"])
def test_reactive_beats_forward_and_structures_obey_the_level(level: str):
    seeds = [1, 2, 3, 4]
    built = {}
    for name in ("forward", "reactive"):
        env, res = lifetimes(level, name, seeds)
        core = env.core
        np.testing.assert_allclose(res.fitness, res.counts @ WEIGHTS / (5 * WEIGHTS.sum()))
        np.testing.assert_array_equal(res.counts, env.counts())
        assert (core.n_zones() <= 3).all()
        pairs = 0
        for b in range(len(seeds)):
            for i, j in _touching_zone_pairs(core, b):
                pairs += 1
                assert core.block_zone[b, i] == core.block_zone[b, j], "touching zones unmerged"
                ti, tj = core.block_type[b, i], core.block_type[b, j]
                si = side_of(*(core.block_xy[b, j] - core.block_xy[b, i]), core.block_angle[b, i])
                sj = side_of(*(core.block_xy[b, i] - core.block_xy[b, j]), core.block_angle[b, j])
                assert core.accepts[ti, si, tj] and core.accepts[tj, sj, ti], (
                    f"world {b}: {TYPES[tj]} against {TYPES[ti]}.{SIDES[si]} breaks the schema")
        built[name] = (res, pairs)
    forward, reactive = built["forward"][0], built["reactive"][0]
    assert reactive.fitness.mean() > forward.fitness.mean() + 0.03
    assert built["reactive"][1] > 0  # the schema check above saw structures
    if level == "level2":
        assert reactive.counts[:, 1:].sum() > 0  # robots cooperated on B or C blocks


def test_watson_reactive_beats_forward_beats_random_and_b_counts_only_connected_blocks():
    seeds = list(range(1, 11))
    fitness = {}
    for name in ("random", "forward", "reactive"):
        env, res = lifetimes("watson", name, seeds, morphology="sectors-3-r20")
        core = env.core
        found = np.minimum(core.touched.sum(axis=1), core.block_need).sum(axis=1)
        b = res.fitness * (core.n_blocks + core.block_need.sum(axis=1)) - found
        np.testing.assert_allclose(b, np.round(b), atol=1e-9)
        assert (b >= -1e-9).all() and (b <= (core.block_state == 2).sum(axis=1) + 1e-9).all()
        fitness[name] = res.fitness.mean()
    assert fitness["reactive"] > fitness["forward"] + 0.05
    assert fitness["forward"] > fitness["random"] + 0.05


@pytest.mark.parametrize("name", ["random", "reactive"])
def test_identical_seeds_give_identical_lifetimes_in_separate_envs(name: str):
    runs = []
    for _ in range(2):
        env, res = lifetimes("watson", name, [11, 12, 13, 14], morphology="sectors-3-r20")
        runs.append((res, env.core.robot_xy.copy(), env.core.block_xy.copy()))
    (a, xy_a, blocks_a), (b, xy_b, blocks_b) = runs
    np.testing.assert_array_equal(a.fitness, b.fitness)
    np.testing.assert_array_equal(a.counts, b.counts)
    np.testing.assert_array_equal(xy_a, xy_b)
    np.testing.assert_array_equal(blocks_a, blocks_b)
    if name == "reactive":
        assert a.fitness.min() > 0  # blocks were found: the comparison is not of empty runs
    else:  # the controller's own seed matters: the runs compared are not all alike
        env = swarmenv.batched_env("construction-watson", n_worlds=4, morphology="sectors-3-r20")
        run_lifetimes(env, make_baseline("random", seed=1), seed=[11, 12, 13, 14])
        assert not np.allclose(env.core.robot_xy, xy_a)


def test_different_seeds_give_different_layouts_and_reported_seeds_replay_each_world():
    env = swarmenv.batched_env("construction-watson", n_worlds=3, morphology="sectors-3-r20")
    env.reset(seed=[1, 2, 3])
    first = env.core.robot_xy.copy(), env.core.block_xy.copy()
    env.reset(seed=[1, 2, 4])
    np.testing.assert_array_equal(env.core.robot_xy[:2], first[0][:2])
    np.testing.assert_array_equal(env.core.block_xy[:2], first[1][:2])
    assert not np.allclose(env.core.robot_xy[2], first[0][2])
    assert not np.allclose(env.core.block_xy[2], first[1][2])
    # an int seed spreads over the worlds; the reported seeds replay each world on its own
    res = run_lifetimes(env, make_baseline("reactive", env.morphology), seed=0)
    assert len(set(res.seeds)) == 3
    for i, s in enumerate(res.seeds):
        one = swarmenv.batched_env("construction-watson", n_worlds=1, morphology="sectors-3-r20")
        alone = run_lifetimes(one, make_baseline("reactive", one.morphology), seed=[s])
        assert alone.fitness[0] == res.fitness[i]
        np.testing.assert_array_equal(one.core.robot_xy[0], env.core.robot_xy[i])


def test_reactive_turns_toward_a_block_seen_on_the_left():
    ctrl = Reactive(1)
    obs = np.zeros((1, 1, 11), dtype=np.float32)
    obs[0, 0, 8] = 0.4  # colour ranged at +15° (left of the heading) sees a B block
    left, right = ctrl.act(obs)[0, 0]
    assert right > left
    obs[0, 0, 8] = 0.0
    obs[0, 0, 9] = 0.5  # the camera at −15° (right) sees a block needing help
    left, right = ctrl.act(obs)[0, 0]
    assert left > right


def test_unknown_baseline_and_blind_morphology_are_errors():
    with pytest.raises(ValueError, match=r"unknown baseline 'smart'.*forward, random, reactive"):
        make_baseline("smart")
    from swarmenv.morphologies import Morphology, Sensor
    with pytest.raises(ValueError, match="no sensor that sees blocks"):
        Reactive(Morphology("blind", (Sensor("proximity", 0),)))
