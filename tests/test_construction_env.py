"""PettingZoo conformance, seeding, the batched face against single envs, and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, render_test
from pettingzoo.utils.conversions import parallel_to_aec

import swarmenv
from swarmenv import morphologies

CONSTRUCTION_IDS = [i for i in swarmenv.ENV_IDS if i.startswith("construction-")]


def small(env_id: str, **kw):
    """A short lifetime keeps conformance runs quick; everything else is the preset."""
    kw.setdefault("lifetime", 60)
    return swarmenv.parallel_env(env_id, **kw)


@pytest.mark.parametrize("env_id", CONSTRUCTION_IDS)
@pytest.mark.parametrize("morphology", [1, 3, 5, "sectors-6-r20"])
def test_parallel_api(env_id: str, morphology):
    env = small(env_id, morphology=morphology)
    parallel_api_test(env, num_cycles=80)
    assert env.agents == []  # the lifetime ran out within the cycles


@pytest.mark.parametrize("env_id", CONSTRUCTION_IDS)
def test_render_through_aec(env_id: str):
    def env_fn(render_mode=None):
        return parallel_to_aec(small(env_id, lifetime=10, render_mode=render_mode))

    render_test(env_fn)


def test_rgb_frames_show_the_world():
    env = small("construction-level2", render_mode="rgb_array")
    env.reset(seed=3)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    # the three block colours are all on the picture
    pixels = frame.reshape(-1, 3).astype(int)
    for colour in ((40, 90, 220), (40, 170, 60), (210, 40, 40)):
        assert (np.abs(pixels - colour).sum(axis=1) < 10).any()


def _rollout(env, seed: int, steps: int, action_seed: int):
    rng = np.random.default_rng(action_seed)
    obs, infos = env.reset(seed=seed)
    trace = [(obs, infos)]
    for _ in range(steps):
        actions = {a: rng.random(2).astype(np.float32) for a in env.agents}
        trace.append(env.step(actions))
    return trace


def _assert_same(t1, t2):
    assert len(t1) == len(t2)
    for a, b in zip(t1, t2, strict=True):
        for da, db in zip(a, b, strict=True):
            assert da.keys() == db.keys()
            for k in da:
                np.testing.assert_array_equal(np.asarray(da[k]) if not isinstance(da[k], dict)
                                              else sorted(da[k].items()),
                                              np.asarray(db[k]) if not isinstance(db[k], dict)
                                              else sorted(db[k].items()))


@pytest.mark.parametrize("env_id", ["construction-level1", "construction-level3"])
def test_same_seed_same_200_steps(env_id: str):
    t1 = _rollout(small(env_id, morphology=1, lifetime=300), 7, 200, 1)
    t2 = _rollout(small(env_id, morphology=1, lifetime=300), 7, 200, 1)
    _assert_same(t1, t2)
    # and the run is not trivially constant: something was seen and something moved
    assert any(np.any(o != t1[0][0][a]) for a, o in t1[-1][0].items())


def test_different_seeds_give_different_layouts():
    e = small("construction-level3")
    e.reset(seed=1)
    p1 = e.core.robot_xy.copy()
    e.reset(seed=2)
    assert not np.allclose(p1, e.core.robot_xy)
    e.reset(seed=1)
    np.testing.assert_array_equal(p1, e.core.robot_xy)


def test_unseeded_reset_continues_the_seeded_stream():
    e1, e2 = small("construction-level2"), small("construction-level2")
    e1.reset(seed=5)
    e2.reset(seed=5)
    e1.reset()
    e2.reset()
    np.testing.assert_array_equal(e1.core.robot_xy, e2.core.robot_xy)


@pytest.mark.parametrize("env_id", ["construction-level2", "construction-level3"])
def test_batched_face_equals_separate_parallel_envs(env_id: str):
    seeds, steps, morph = [11, 12, 13], 150, 1
    batch = swarmenv.batched_env(env_id, n_worlds=len(seeds), morphology=morph)
    singles = [swarmenv.parallel_env(env_id, morphology=morph) for _ in seeds]
    obs_b = batch.reset(seed=seeds)
    for i, (env, s) in enumerate(zip(singles, seeds, strict=True)):
        obs, _ = env.reset(seed=s)
        np.testing.assert_array_equal(obs_b[i], np.stack([obs[a] for a in env.agents]))
    rng = np.random.default_rng(0)
    start = batch.core.robot_xy.copy()
    for _ in range(steps):
        act = rng.random((len(seeds), batch.n_robots, 2))
        obs_b, rew_b, _, _, info_b = batch.step(act)
        for i, env in enumerate(singles):
            obs, rew, _, _, info = env.step(
                {a: act[i, j] for j, a in enumerate(env.possible_agents)})
            np.testing.assert_array_equal(obs_b[i], np.stack([obs[a] for a in env.possible_agents]))
            np.testing.assert_array_equal(rew_b[i], [rew[a] for a in env.possible_agents])
            assert info_b["fitness"][i] == info["robot_0"]["fitness"]
            np.testing.assert_array_equal(batch.core.robot_xy[i], env.core.robot_xy[0])
    assert not np.allclose(batch.core.robot_xy, start)  # the worlds did evolve


def test_threaded_stepping_gives_the_same_worlds_as_stepping_in_turn():
    from swarmenv.controllers import make_baseline

    seeds, morph = list(range(20, 27)), 3  # 7 worlds over 3 threads: uneven groups
    envs = [swarmenv.batched_env("construction-level3", n_worlds=len(seeds), morphology=morph,
                                 threads=t) for t in (1, 3)]
    obs = [e.reset(seed=seeds) for e in envs]
    ctrl = make_baseline("reactive", morph)  # pushes blocks: attaching and connecting happen
    for _ in range(400):
        act = ctrl.act(obs[0])
        out = [e.step(act) for e in envs]
        np.testing.assert_array_equal(out[0][0], out[1][0])
        np.testing.assert_array_equal(out[0][1], out[1][1])
        obs = [o[0] for o in out]
    np.testing.assert_array_equal(envs[0].core.robot_xy, envs[1].core.robot_xy)
    np.testing.assert_array_equal(envs[0].core.block_state, envs[1].core.block_state)
    assert envs[0].counts().sum() > 0  # blocks did connect along the way
    with pytest.raises(ValueError, match="threads must be a positive integer, got 0"):
        swarmenv.batched_env("construction-level3", threads=0)


@pytest.mark.parametrize(("morphology", "n"), [(1, 11), (2, 8), (3, 4), (4, 6), (5, 11),
                                               ("sectors-3-r20", 3), ("sectors-10-r50", 10)])
def test_observation_length_is_the_sensor_count(morphology, n: int):
    env = small("construction-level3", morphology=morphology)
    obs, _ = env.reset(seed=0)
    assert env.observation_space("robot_0").shape == (n,)
    assert all(o.shape == (n,) and o.dtype == np.float32 for o in obs.values())


def test_morphology_5_disabled_sensors_read_zero():
    env = swarmenv.batched_env("construction-level2", n_worlds=4, morphology=5)
    obs = env.reset(seed=0)
    off = ~np.array(morphologies.get(5).flags)
    for _ in range(20):
        obs, *_ = env.step(np.ones((4, env.n_robots, 2)))
        assert not obs[..., off].any()
    assert obs[..., ~off].any()


def test_rewards_sum_to_the_lifetime_fitness():
    env = swarmenv.batched_env("construction-level1", n_worlds=4, morphology=3, lifetime=400)
    env.reset(seed=3)
    total = np.zeros(4)
    done = False
    while not done:
        _, rew, _, trunc, _ = env.step(np.ones((4, env.n_robots, 2)))
        assert (rew == rew[:, :1]).all()  # shared by the team
        total += rew[:, 0]
        done = trunc.all()
    np.testing.assert_allclose(total, env.fitness(), atol=1e-12)
    assert env.fitness().max() > 0  # forward robots do build something on level 1
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.ones((4, env.n_robots, 2)))


def test_out_of_range_actions_are_clipped():
    e1 = swarmenv.batched_env("construction-level2", n_worlds=1)
    e2 = swarmenv.batched_env("construction-level2", n_worlds=1)
    e1.reset(seed=4)
    e2.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(30):
        a = rng.normal(0.5, 2.0, (1, e1.n_robots, 2))
        o1, *_ = e1.step(a)
        o2, *_ = e2.step(np.clip(a, 0, 1))
        np.testing.assert_array_equal(o1, o2)


def test_bad_input_names_what_was_wrong():
    with pytest.raises(ValueError, match=r"unknown env id 'construction-level9'.*construction-level3"):
        swarmenv.parallel_env("construction-level9")
    with pytest.raises(ValueError, match=r"unknown morphology 'banana'.*sectors-N-rR"):
        swarmenv.parallel_env("construction-level3", morphology="banana")
    with pytest.raises(TypeError, match=r"unknown construction config key\(s\) 'n_robts'.*n_robots"):
        swarmenv.parallel_env("construction-level3", n_robts=3)
    with pytest.raises(ValueError, match="positive integer"):
        swarmenv.parallel_env("construction-level3", n_robots=0)
    env = swarmenv.parallel_env("construction-level3")
    env.reset(seed=0)
    actions = {a: np.array([0.5, 0.5]) for a in env.agents}
    actions["robot_3"] = np.array([np.nan, 0.2])
    with pytest.raises(ValueError, match=r"world 0 robot 3 .*nan.*finite"):
        env.step(actions)
    with pytest.raises(KeyError, match="missing"):
        env.step({"robot_0": np.array([0.5, 0.5])})
    batch = swarmenv.batched_env("construction-level3", n_worlds=2)
    batch.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2, 15, 2\)"):
        batch.step(np.ones((2, 15)))
    with pytest.raises(ValueError, match="one seed per world"):
        batch.reset(seed=[1, 2, 3])


def test_zone_bookkeeping_matches_the_block_states():
    env = swarmenv.batched_env("construction-level1", n_worlds=6, morphology=3)
    env.reset(seed=9)
    for _ in range(500):
        env.step(np.ones((6, env.n_robots, 2)))
    core = env.core
    in_zone = core.block_state == 2
    recount = np.stack([(in_zone & (core.block_type == t)).sum(axis=1) for t in range(3)], axis=1)
    np.testing.assert_array_equal(env.counts(), recount)
    zones = [len(set(z[z >= 0].tolist())) for z in core.block_zone]
    np.testing.assert_array_equal(core.n_zones(), zones)
    assert recount.sum() > 0
    assert ((core.block_zone >= 0) == in_zone).all()
