"""Baselines run whole 1000-step lifetimes on every level through the batched face."""

from __future__ import annotations

import numpy as np
import pytest

import swarmenv
from swarmenv.controllers import BASELINES, Reactive, make_baseline, run_lifetimes


@pytest.mark.parametrize("level", ["level1", "level2", "level3"])
def test_baselines_run_full_lifetimes(level: str):
    results = {}
    for name in BASELINES:
        env = swarmenv.batched_env(f"construction-{level}", n_worlds=3, morphology=1)
        res = run_lifetimes(env, make_baseline(name, 1, seed=0), seed=[1, 2, 3])
        assert env.core.t == 1000
        assert ((res.fitness >= 0) & (res.fitness <= 1)).all()
        results[name] = res
    if level == "level1":
        assert results["forward"].fitness.max() > 0  # forward is strong on level 1
        assert results["reactive"].fitness.mean() > results["random"].fitness.mean()


def test_watson_baselines_run():
    env = swarmenv.batched_env("construction-watson", n_worlds=2, morphology="sectors-3-r20")
    res = run_lifetimes(env, make_baseline("reactive", env.morphology), seed=0)
    assert env.core.t == 120
    assert (res.fitness > 0).all()  # 30 robots touch some blocks in 120 steps


def test_random_baseline_is_seeded():
    env = swarmenv.batched_env("construction-level2", n_worlds=2)
    a = run_lifetimes(env, make_baseline("random", seed=5), seed=0, steps=50)
    xy = env.core.robot_xy.copy()
    run_lifetimes(env, make_baseline("random", seed=5), seed=0, steps=50)
    np.testing.assert_array_equal(xy, env.core.robot_xy)
    assert a.seeds == env.core.seeds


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
