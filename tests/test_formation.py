"""The formation env: conformance, seeding, drop-outs, and the formation metrics on known shapes."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, render_test
from pettingzoo.utils.conversions import parallel_to_aec

import swarmenv
from swarmenv.envs.formation.shapes import (
    angle_error,
    chain_error,
    chain_layout,
    chain_match,
    chain_place,
    nn_error,
)
from swarmenv.sim.seeding import world_seeds


@pytest.mark.parametrize("config", [
    {"robots": 7},
    {"robots": 12, "formation": "square", "range_noise": 0.05, "bearing_noise": 0.05},
    {"robots": 6, "formation": "wedge", "dropouts": ((5, 2), (9, 4)), "goal": (3.0, 0.0)},
    {"robots": 5, "formation": "line", "walls": True, "obstacles": ((1.0, 1.0, 0.3),)},
])
def test_parallel_api(config):
    env = swarmenv.parallel_env("formation", lifetime=40, **config)
    parallel_api_test(env, num_cycles=60)


def test_render_through_aec():
    render_test(lambda render_mode=None: parallel_to_aec(
        swarmenv.parallel_env("formation", robots=5, lifetime=5, render_mode=render_mode)))


def _rollout(seed: int, steps: int = 200):
    env = swarmenv.parallel_env("formation", robots=8, range_noise=0.1, bearing_noise=0.1,
                                dropouts=((50, 3),), lifetime=300)
    rng = np.random.default_rng(1)
    obs, _ = env.reset(seed=seed)
    trace = [np.stack(list(obs.values()))]
    for _ in range(steps):
        obs, rew, _, _, info = env.step({a: rng.uniform(-1, 1, 2) for a in env.agents})
        trace.append(np.concatenate([np.stack(list(obs.values())).ravel(),
                                     list(rew.values()), [info["robot_0"]["error"]]]))
    return trace


def test_same_seed_same_200_steps_with_noise_and_a_dropout():
    a, b, c = _rollout(3), _rollout(3), _rollout(4)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert any(not np.array_equal(x, y) for x, y in zip(a, c, strict=False))


def test_a_dropout_terminates_the_agent_and_hides_it():
    env = swarmenv.parallel_env("formation", robots=6, dropouts=((3, 2),), lifetime=20)
    obs, _ = env.reset(seed=0)
    for _ in range(3):
        obs, _, term, _, info = env.step({a: np.zeros(2) for a in env.agents})
    assert term["robot_2"] and not term["robot_1"]
    assert "robot_2" not in env.agents and info["robot_0"]["active"] == 5
    k = env.config.max_neighbours
    ids = np.stack([o[1:1 + 4 * k].reshape(k, 4) for o in obs.values() if o[0] != 2])
    assert not ((ids[..., 0] > 0) & (ids[..., 3] == 2)).any()  # nobody senses it any more
    env.remove("robot_4")  # by hand, mid-episode
    _, _, term, _, info = env.step({a: np.zeros(2) for a in env.agents})
    assert term["robot_4"] and "robot_4" not in env.agents and info["robot_0"]["active"] == 4


def test_sensing_radius_limits_the_neighbours():
    env = swarmenv.batched_env("formation", robots=10, sensing_radius=0.8)
    obs = env.reset(seed=5)
    k = env.config.max_neighbours
    nb = obs[..., 1:1 + 4 * k].reshape(1, 10, k, 4)
    present = nb[..., 0] > 0
    assert (nb[..., 1][present] <= 0.8).all()
    pos = env.core.pos[0]
    d = np.linalg.norm(pos[:, None] - pos[None], axis=-1) + np.eye(10) * 9
    np.testing.assert_array_equal(present.sum(-1)[0], np.minimum((d <= 0.8).sum(1), k))


def _triangular(n_side: int, r: float) -> np.ndarray:
    return np.array([[i * r + (j % 2) * r / 2, j * r * math.sqrt(3) / 2]
                     for i in range(n_side) for j in range(n_side)])


def test_metrics_of_perfect_and_distorted_lattices():
    tri = _triangular(4, 1.0)[None]
    sq = np.array([[i, j] for i in range(4) for j in range(4)], dtype=float)[None]
    on = np.ones((1, 16), dtype=bool)
    assert nn_error(tri, on, 1.0)[0] == pytest.approx(0.0, abs=1e-12)
    assert angle_error(tri, on, 1.0, 60.0)[0] == pytest.approx(0.0, abs=1e-9)
    assert angle_error(sq, on, 1.0, 90.0)[0] == pytest.approx(0.0, abs=1e-9)
    assert angle_error(sq, on, 1.0, 60.0)[0] > 10  # a square lattice is no triangular one
    assert nn_error(sq * 1.1, on, 1.0)[0] == pytest.approx(0.1)
    off = on.copy()
    off[0, 0] = False
    moved = sq.copy()
    moved[0, 0] = [-50, -50]  # an inactive robot does not count
    assert nn_error(moved, off, 1.0)[0] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("formation", ["line", "column", "wedge", "diamond"])
def test_chain_error_matches_the_shape_whoever_stands_where(formation: str):
    _, places = chain_layout(formation, 9, 1.0)
    assert len({tuple(np.round(t, 9)) for t in places}) == 9  # nobody shares a place
    rng = np.random.default_rng(0)
    pos = (places[rng.permutation(9)] + [5.0, -3.0])[None]  # any robot in any place, moved
    on = np.ones((1, 9), dtype=bool)
    assert chain_error(pos, on, formation, 1.0)[0] == pytest.approx(0.0, abs=1e-9)
    mirrored = pos * [1.0, -1.0]  # the longer arm on the other side is the same shape
    if formation in ("wedge", "diamond"):
        assert chain_error(mirrored, on, formation, 1.0)[0] == pytest.approx(0.0, abs=1e-9)
    shifted = pos.copy()
    shifted[0, 4] += [0.3, 0.4]  # one robot 0.5 R off its place (the fit shares it out)
    assert 0.5 / 9 - 1e-9 <= chain_error(shifted, on, formation, 1.0)[0] <= 2 * 0.5 / 9 + 1e-9
    mean, worst = chain_match(shifted, on, formation, 1.0)
    assert worst[0] == pytest.approx(0.5 * 8 / 9)  # the fit moved the others 0.5/9 toward it
    assert mean[0] == pytest.approx((0.5 * 8 / 9 + 8 * 0.5 / 9) / 9)
    assert chain_error(pos * 1.3, on, formation, 1.0)[0] > 0.1  # stretched is not the shape
    off = on.copy()
    off[0, 2] = False  # 8 robots left: only the 8-robot shape counts
    _, eight = chain_layout(formation, 8, 1.0)
    gone = pos.copy()
    gone[0, on[0] & ~off[0]] = [99.0, 99.0]
    gone[0, off[0]] = eight + np.array([1.0, 1.0])
    assert chain_error(gone, off, formation, 1.0)[0] == pytest.approx(0.0, abs=1e-9)


def test_chain_places_of_the_diamond_open_then_close():
    arm, places = chain_layout("diamond", 11, 1.0)
    left = places[arm == 1]
    lateral = np.round(left[:, 1] / (1 / math.sqrt(2)))
    assert lateral.tolist() == [1, 2, 3, 2, 1]
    assert np.allclose(np.diff(left[:, 0]), -1 / math.sqrt(2))
    assert chain_place("column", np.array(1), np.array(3), 11, 2.0).tolist() == [-6.0, 0.0]


def test_bad_config_and_actions():
    with pytest.raises(ValueError, match="unknown formation 'circle'"):
        swarmenv.parallel_env("formation", formation="circle")
    with pytest.raises(TypeError, match=r"unknown formation config key\(s\) 'spacingg'"):
        swarmenv.parallel_env("formation", spacingg=2)
    env = swarmenv.batched_env("formation", robots=3)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="world 0 robot 1"):
        env.step(np.array([[[0, 0], [np.nan, 0], [0, 0]]]))
    other = swarmenv.batched_env("formation", robots=3)
    other.reset(seed=0)
    for _ in range(10):  # norms above 1 are scaled to 1
        env.step(np.full((1, 3, 2), 5.0))
        other.step(np.full((1, 3, 2), 1 / math.sqrt(2)))
    np.testing.assert_allclose(env.core.pos, other.core.pos, atol=1e-12)
    assert env.core.metrics()["distance"][0] == pytest.approx(10 * 0.1 * 0.3, rel=0.1)


def _runs(name: str, robots: int, steps: int = 2000, worlds: int = 5,
          drop: tuple[int, list[int]] | None = None, seed: int | list[int] = 0):
    """Run a reference controller in ``worlds`` seeded worlds; ``drop`` = (step, robots)
    removes robot ``drop[1][b]`` from world ``b`` at that step."""
    from swarmenv.envs.formation.controllers import formation_of, make_controller

    env = swarmenv.batched_env("formation", n_worlds=worlds, robots=robots, formation=formation_of(name),
                               lifetime=steps)
    obs = env.reset(seed=seed)
    ctrl = make_controller(name, env.config)
    start = env.core.metrics()["error"]
    before = None
    for t in range(steps):
        if drop is not None and t == drop[0]:
            before = env.core.metrics()
            for b in range(worlds):
                env.remove(b, drop[1][b])
            obs = env.core.observe()
        obs, *_, info = env.step(ctrl.act(obs))
    return start, before, info


LATTICES = ["physicomimetics-triangle", "physicomimetics-square"]
CHAIN_NAMES = ["chain-line", "chain-column", "chain-wedge", "chain-diamond"]

# 7 robots: the drop at step 800 of 1600; 20 robots: at step 1500 of 2500 (chains of 20
# form in 700-1250 steps at seed 0). ``who`` 0 is the chain's conductor, the others robots of
# an arm.
_DROPS = {7: (1600, 800, (0, 3)), 20: (2500, 1500, (0, 10))}


@functools.cache
def _dropout_runs(name: str, robots: int):
    """The 5 worlds of ``reset(seed=0)`` twice over, one copy losing each robot of
    ``_DROPS``: a world depends only on its seed, so one batch serves every test below."""
    steps, drop, who = _DROPS[robots]
    seeds = world_seeds(0, 5, np.random.default_rng())
    return _runs(name, robots, steps=steps, worlds=10, seed=seeds * 2,
                 drop=(drop, [who[0]] * 5 + [who[1]] * 5))


# The bounds the closing note states: formed = nearest-neighbour error < 0.1 R and angular
# error < 10° (lattices), or chain shape error < 0.1 R (chains), within 2000 steps (200 s)
# for 7 and 20 robots, in all 5 seeded worlds: here by the step of the drop (800 and 1500),
# and again with one robot fewer at the end; 100 robots: slow-marked tests.
@pytest.mark.parametrize("name", LATTICES + CHAIN_NAMES)
@pytest.mark.parametrize("robots", [7, 20])
def test_reference_controllers_form_from_random_starts(name: str, robots: int):
    start, before, _ = _dropout_runs(name, robots)
    assert (start > 0.2).all()  # from far off
    assert (before["formed_at"] >= 0).all(), before["formed_at"]
    assert before["formed"].all(), before["error"]  # and still formed at the drop
    np.testing.assert_array_equal(before["error"][:5], before["error"][5:])  # twins until then


@pytest.mark.parametrize("name", LATTICES + CHAIN_NAMES)
def test_reference_controllers_form_with_noisy_sensing(name: str):
    """5 % range noise and 0.05 rad bearing noise: 20 robots still form within 2000 steps."""
    from swarmenv.envs.formation.controllers import formation_of, make_controller

    env = swarmenv.batched_env("formation", n_worlds=5, robots=20, formation=formation_of(name),
                               lifetime=2000, range_noise=0.05, bearing_noise=0.05)
    obs = env.reset(seed=0)
    ctrl = make_controller(name, env.config)
    for _ in range(2000):
        obs, *_, info = env.step(ctrl.act(obs))
    assert (info["formed_at"] >= 0).all(), info["formed_at"]
    assert (info["error"] < 0.15).all(), info["error"]


@pytest.mark.parametrize("patience", [0, None])
def test_a_robot_hanging_at_a_diagonal_flips_its_spin_and_joins(patience):
    """Robot 2 senses only robot 0, of its own spin, at the diagonal distance √2·R: without
    spin flips that is an equilibrium; with them it turns odd and joins robot 0 at R."""
    from swarmenv.envs.formation.controllers import Physicomimetics

    env = swarmenv.batched_env("formation", robots=3, formation="square", lifetime=600)
    env.reset(seed=0)
    core = env.core
    start = np.array([[[10.0, 10.0], [9.0, 10.0], [11.0, 11.0]]])
    core.io.place(start, np.zeros((1, 3)), np.zeros((1, 0, 2)), np.zeros((1, 0)))
    core._pull()
    obs = core.observe()
    ctrl = Physicomimetics(env.config, square=True, patience=patience)
    for _ in range(600):
        obs, *_, info = env.step(ctrl.act(obs))
    if patience == 0:
        assert ctrl.spin[0].tolist() == [0, 1, 0]
        assert np.linalg.norm(core.pos[0, 2] - core.pos[0, 0]) == pytest.approx(math.sqrt(2), abs=0.05)
        assert not info["formed"][0]
    else:
        assert ctrl.spin[0].tolist() == [0, 1, 1]
        assert info["formed"][0], info  # nearest-neighbour error < 0.1, angles < 10°


@pytest.mark.parametrize("name", LATTICES + CHAIN_NAMES)
@pytest.mark.parametrize(("robots", "who"), [(7, 0), (7, 3), (20, 0), (20, 10)])
def test_the_formation_survives_a_robot_dropping_out(name: str, robots: int, who: int):
    """``who`` 0 is the chain's conductor, the others robots of an arm."""
    _, before, info = _dropout_runs(name, robots)
    mine = slice(0, 5) if who == _DROPS[robots][2][0] else slice(5, 10)
    assert before["formed"][mine].all(), before["error"]  # formed before the drop ...
    assert info["active"][mine].tolist() == [robots - 1] * 5
    assert info["formed"][mine].all(), info["error"]  # ... and again with one robot fewer


# 100 robots: the lattices within 4000 steps, the chains within 12000 (a chain grows one
# robot at a time, and the wedge's arms are long); robot 50 drops out well before the end.
@pytest.mark.slow
@pytest.mark.parametrize("name", LATTICES + CHAIN_NAMES)
def test_reference_controllers_form_with_100_robots(name: str):
    steps, drop = (4000, 2500) if name in LATTICES else (12000, 9500)
    _, _, info = _runs(name, 100, steps=steps, worlds=2, drop=(drop, [50, 50]))
    assert (info["formed_at"] >= 0).all(), info["formed_at"]
    assert (info["error"] < 0.15).all(), info["error"]


def test_formation_command_json_and_exit_codes(tmp_path):
    import json
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "swarmenv.formation", "run", "physicomimetics-square",
                          "--robots", "7", "--steps", "600", "--json", "--render",
                          str(tmp_path / "f.gif")], capture_output=True, text=True, timeout=300)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert out.returncode == (0 if result["reached"] else 1)
    assert {"nn_error", "angle_error", "distance", "reached", "in_formation"} <= set(result)
    assert (tmp_path / "f.gif").read_bytes()[:3] == b"GIF"
    bad = subprocess.run([sys.executable, "-m", "swarmenv.formation", "run", "chain-circle"],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "valid: physicomimetics-triangle" in bad.stderr
