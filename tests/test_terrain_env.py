"""The terrain env: conformance, seeding, the two faces step for step, falls, pushing, sensors, render."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, render_test
from pettingzoo.utils.conversions import parallel_to_aec

import swarmenv
from swarmenv.envs.terrain.env import ACTION_HIGH, ACTION_LOW, OBJECT_RGB
from swarmenv.sim.ground import FLOOR, GROUND_RGB, HOLE, LEFT_BAR, PIPE, REFLECTIVE, RIGHT_BAR
from swarmenv.sim.groups import connect, poses, shovel
from swarmenv.sim.sbot import SBotSpec
from swarmenv.sim.terrain import TerrainConfig

SPEC = SBotSpec()
T = TerrainConfig()
K = 24  # camera entries with the default config
GRIP, OBJECT, FALLEN = 14 + 4 * K, 19 + 4 * K, 20 + 4 * K
D = 2 * SPEC.radius + SPEC.grip_reach  # centre to centre of gripped robots
OBJ = np.array([T.band_x - T.object_diameter / 2, T.width / 4])  # object 0 of the basic arena


def _act(n: int, wheels=(0.0, 0.0), grip: float = 0.0, tracks=0.0) -> np.ndarray:
    """Actions ``[n, 14]``: the same tracks and gripper for all, LEDs off, no symbols."""
    act = np.zeros((n, 14))
    act[:, 0:2] = wheels
    act[:, 2] = grip
    act[:, 11:13] = -1
    act[:, 13] = tracks
    return act


def _random_act(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Random actions, tracks mostly forward so that robots reach the bridged hole."""
    act = rng.uniform(ACTION_LOW, ACTION_HIGH, size=(*shape, 14))
    act[..., 0:2] = np.clip(0.9 + 0.2 * rng.standard_normal((*shape, 2)), -1, 1)
    act[..., 13] = 0.2 * rng.standard_normal(shape)
    return act


@pytest.mark.parametrize(("env_id", "config"), [
    ("terrain-basic", {"robots": 4}),
    ("terrain-scalable", {"robots": 20, "camera_noise": 0.05}),
])
def test_parallel_api(env_id, config):
    env = swarmenv.parallel_env(env_id, lifetime=40, **config)
    parallel_api_test(env, num_cycles=60)


def test_render_through_aec():
    render_test(lambda render_mode=None: parallel_to_aec(
        swarmenv.parallel_env("terrain-basic", robots=4, lifetime=5, render_mode=render_mode)))


def _rollout(seed: int, steps: int = 150):
    env = swarmenv.parallel_env("terrain-basic", robots=4, camera_noise=0.05)
    rng = np.random.default_rng(1)
    obs, _ = env.reset(seed=seed)
    trace = [np.stack(list(obs.values()))]
    for _ in range(steps):
        if not env.agents:  # all fell
            break
        act = {a: _random_act(rng, ()) for a in env.agents}
        obs, _, _, _, info = env.step(act)
        trace.append(np.concatenate([np.concatenate([obs[a] for a in sorted(obs)]),
                                     [next(iter(info.values()))["casualties"]]]))
    return trace, env


def test_same_seed_same_150_steps_and_other_seeds_differ():
    (a, env_a), (b, env_b), (c, _) = _rollout(3), _rollout(3), _rollout(4)
    assert len(a) == len(b) == 151 and len(env_a.agents) == 1  # three fell on the way
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(env_a.core.objects, env_b.core.objects)
    assert env_a.agents == env_b.agents
    assert not np.array_equal(a[0], c[0])  # other starts
    assert any(not np.array_equal(x, y) for x, y in zip(a, c, strict=False))


def test_the_batched_face_equals_the_pettingzoo_face_step_for_step_through_a_fall():
    seeds = [11, 12, 13]
    batch = swarmenv.batched_env("terrain-basic", n_worlds=3, robots=4)
    envs = [swarmenv.parallel_env("terrain-basic", robots=4) for _ in seeds]
    got = batch.reset(seed=seeds)
    for w, (env, seed) in enumerate(zip(envs, seeds, strict=True)):
        obs, _ = env.reset(seed=seed)
        np.testing.assert_array_equal(np.stack([obs[a] for a in env.possible_agents]), got[w])
    rng = np.random.default_rng(7)
    fell_at = None
    for t in range(160):
        act = _random_act(rng, (3, 4))  # fallen robots get actions too: the batch ignores them
        obs, rew, term, trunc, info = batch.step(act)
        for w, env in enumerate(envs):
            live = list(env.agents)
            if not live:  # the PettingZoo episode is over: all its robots fell
                assert term[w].all()
                continue
            o, r, te, tr, inf = env.step({a: act[w, env._index[a]] for a in live})
            for a in live:
                i = env._index[a]
                np.testing.assert_array_equal(o[a], obs[w, i], err_msg=f"step {t} world {w} {a}")
                assert r[a] == rew[w, i] and te[a] == term[w, i] and tr[a] == trunc[w, i]
                assert inf[a]["casualties"] == info["casualties"][w]
                assert inf[a]["pushed"] == info["pushed"][w]
            assert [a for a in live if not te[a]] == env.agents
            np.testing.assert_array_equal(env.core.pos[0], batch.core.pos[w])
        if fell_at is None and term.any():
            fell_at = t
            was = term.copy()
        if fell_at is not None:
            assert term[was].all()  # terminated from then on
            np.testing.assert_array_equal(obs[..., FALLEN], term)
            assert not any(batch.core.bots[w].leds[i].any() for w, i in np.argwhere(term))  # LEDs off
    assert fell_at is not None and fell_at < 140, "some robot drove into the bridged hole and fell"
    assert (batch.casualties == term.sum(1)).all() and batch.casualties.sum() >= 1


def test_a_robot_driven_into_the_gap_falls_terminates_and_counts_as_a_casualty():
    env = swarmenv.parallel_env("terrain-basic", robots=4)
    env.reset(seed=0)
    core = env.core
    # robot 0 3 cm short of the gap; robot 1 right behind it; robots 2 and 3 well away
    xy = np.array([[[T.gap_x - 0.03, 1.0], [T.gap_x - 0.15, 1.0], [3.0, 0.4], [3.0, 1.6]]])
    core.place(xy, np.zeros((1, 4)))
    cruise = SPEC.cruise_speed / SPEC.max_speed
    seen, fell_at = None, None
    for step in range(1, 10):
        act = dict(zip(env.agents, _act(len(env.agents)), strict=True))
        if "robot_0" in act:
            act["robot_0"] = _act(1, (cruise, cruise))[0]
        obs, _, term, _, info = env.step(act)
        if seen is None:
            seen = obs["robot_1"][6]  # robot 1 sees robot 0 ahead while it stands
        if term.get("robot_0"):
            fell_at = step
            break
    assert fell_at is not None and fell_at <= 4 and term["robot_0"]
    assert obs["robot_0"][FALLEN] == 1 and not any(term[a] for a in ("robot_1", "robot_2", "robot_3"))
    assert env.agents == ["robot_1", "robot_2", "robot_3"]
    assert all(info[a]["casualties"] == 1 for a in info)
    assert T.gap_x - 0.01 < core.pos[0, 0, 0] < T.gap_x + 0.02  # it fell at the edge
    assert seen > 0 and obs["robot_1"][6] == 0  # robot 1 no longer sees it
    held = core.pos[0, 0].copy()
    for _ in range(5):
        obs, _, term, _, info = env.step(dict(zip(env.agents, _act(3, (1.0, 1.0)), strict=True)))
    assert "robot_0" not in obs and env.agents == ["robot_1", "robot_2", "robot_3"]
    assert info["robot_2"]["casualties"] == 1
    np.testing.assert_array_equal(core.pos[0, 0], held)  # it stays where it fell
    assert core.bots[0].gripping[0] == -1 and not core.bots[0].leds[0].any()


def _pushing(xy: np.ndarray, angle: np.ndarray, grips, steps: int):
    """Robots placed at ``xy[4, 2]``, ``angle[4]``, gripped as ``grips`` (robots not in it
    stand still), driving at full speed with their tracks turned toward the light."""
    batch = swarmenv.batched_env("terrain-basic", robots=4)
    batch.reset(seed=0)
    core = batch.core
    core.place(xy[None], angle[None])
    connect(core.bots[0], grips, core.pos[0], core.angle[0])
    pushers = sorted({i for g in grips for i in g[:2]}) or [0]
    start = core.objects[0].copy()
    trace = []
    for _ in range(steps):
        act = _act(4)[None]
        act[0, pushers, 0:2] = 1.0
        act[0, [g[0] for g in grips], 2] = 1.0  # keep the grips closed
        act[0, :, 13] = -core.angle[0]  # tracks turned toward +x
        _, rew, _, _, info = batch.step(act)
        trace.append((rew[0].copy(), int(info["pushed"][0]), info["pushed_at"][0].copy()))
    return batch, start, trace


def test_a_shovel_of_four_pushes_an_object_and_the_infos_say_when():
    arm = D / math.sqrt(2)
    contact = T.object_diameter / 2 + SPEC.radius + 0.002
    seed = (OBJ[0] - arm - math.sqrt(contact ** 2 - arm ** 2), OBJ[1])  # its blade touches the object
    xy, angle = poses(shovel(), 4, seed, 0.0)
    batch, start, trace = _pushing(xy, angle, shovel(), 40)
    count = [c for _, c, _ in trace]
    first = count.index(1)  # the step (from 0) at which it counted as pushed
    assert count[-1] == 1 and first < 20  # 1.6 s
    rew, _, at = trace[first]
    assert at[0] == pytest.approx((first + 1) * 0.1) and np.isnan(at[1])
    np.testing.assert_array_equal(rew, np.ones(4))
    assert all(r.sum() == 0 for k, (r, _, _) in enumerate(trace) if k != first)
    moved = batch.core.objects[0, 0] - start[0]
    assert moved[0] >= 0.3 and abs(moved[1]) < 0.02
    assert len(batch.core.graph()) == 3 and batch.casualties[0] == 0
    np.testing.assert_array_equal(batch.pushed, [[True, False]])
    assert batch.pushed_at[0, 0] == at[0]


def test_one_robot_pushing_does_not_move_an_object():
    xy = np.array([[OBJ[0] - T.object_diameter / 2 - SPEC.radius - 0.002, OBJ[1]],
                   [3.0, 0.4], [3.0, 1.0], [3.0, 1.6]])
    batch, start, trace = _pushing(xy, np.zeros(4), [], 50)
    assert batch.core.pos[0, 0, 0] == pytest.approx(xy[0, 0], abs=0.02)  # it stayed at the object
    assert np.linalg.norm(batch.core.objects[0, 0] - start[0]) < 0.02
    assert trace[-1][1] == 0 and np.isnan(trace[-1][2]).all()
    assert all(r.sum() == 0 for r, _, _ in trace)


def test_ground_codes_light_bearing_and_object_reading():
    batch = swarmenv.batched_env("terrain-basic", robots=6)
    batch.reset(seed=0)
    core = batch.core
    right_pipe = T.width / 2 - T.pipe_spacing / 2
    xy = np.array([[0.5, 1.0], [1.9, 0.5], [1.96, 1.0], [3.95, 1.0], [T.gap_x + T.gap / 2, 1.0],
                   [2.25, right_pipe]])
    core.place(xy[None], np.zeros((1, 6)))
    obs = core.observe()[0]
    np.testing.assert_array_equal(obs[:, :4], [
        [FLOOR] * 4, [REFLECTIVE] * 4,
        [HOLE, REFLECTIVE, LEFT_BAR, RIGHT_BAR],  # facing the light between the bar codes
        [HOLE, FLOOR, FLOOR, FLOOR],              # 5 cm short of the gap
        [HOLE] * 4,                               # in it
        [PIPE, PIPE, HOLE, HOLE],                 # along the right pipe
    ])
    # the light is at (9, 1): dead ahead, to the right, behind, ahead-left
    light_xy = np.array([[1.0, 1.0], [1.0, 1.0], [7.0, 1.0], [8.0, 0.0], [3.0, 0.3], [5.0, 1.8]])
    angle = np.array([0.0, math.pi / 2, math.pi, 0.0, 0.7, -1.1])
    core.place(light_xy[None], angle[None])
    obs = core.observe()[0]
    np.testing.assert_allclose(obs[:4, 4:6], [[1, 0], [0, -1], [-1, 0], [math.sqrt(0.5)] * 2], atol=1e-6)
    want = np.arctan2(1.0 - light_xy[:, 1], 9.0 - light_xy[:, 0]) - angle
    np.testing.assert_allclose(obs[:, 4:6], np.stack([np.cos(want), np.sin(want)], -1), atol=1e-6)
    # object 0 at OBJ: 5 cm ahead, the same facing away, 20 cm ahead, beside, 25° and 40° off the front
    rim = T.object_diameter / 2 + SPEC.radius
    def off(gap: float, bearing: float) -> np.ndarray:  # robot centre with the object at this gap and bearing
        return OBJ - (rim + gap) * np.array([math.cos(bearing), math.sin(bearing)])

    at = [(off(0.05, 0.0), 0.0), (off(0.05, 0.0), math.pi), (off(0.2, 0.0), 0.0),
          (off(0.05, -math.pi / 2), 0.0),
          (off(0.03, 0.4), 0.4 - math.radians(25)), (off(0.03, -0.4), -0.4 + math.radians(40))]
    core.place(np.array([[p for p, _ in at]]), np.array([[a for _, a in at]]))
    obs = core.observe()[0]
    assert obs[:, OBJECT].tolist() == [1, 0, 0, 0, 1, 0]
    assert obs[:, FALLEN].tolist() == [0] * 6
    # the proximity ring sees the walls of the 8 m × 2 m arena: robot 0 5 cm from the far
    # wall's surface (5 cm inside the edge); the objects: robots 1 and 2 5 cm from object 0,
    # facing it and beside it, robot 3 (fallen) in front of robot 4
    beside = off(0.05, math.pi / 2)
    core.place(np.array([[[4.6, T.width - 0.05 - SPEC.radius - 0.05], off(0.05, 0.0), beside,
                          [3.0, 1.0], [3.0 - 2 * SPEC.radius - 0.05, 1.0], [0.5, 1.0]]]), np.zeros((1, 6)))
    prox = core.observe()[0, :, 6:14]
    assert prox[0, 2] == pytest.approx(1 - 0.05 / 0.15, abs=1e-6) and prox[0, 0] == prox[0, 4] == 0
    assert prox[1, 0] == pytest.approx(1 - 0.05 / 0.15, abs=1e-6) and prox[1, 1] > 0 and prox[1, 4] == 0
    assert prox[2, 2] == pytest.approx(1 - 0.05 / 0.15, abs=1e-6) and prox[2, 0] == 0
    assert prox[4, 0] == pytest.approx(1 - 0.05 / 0.15, abs=1e-6)
    core.falls.fallen[0, 3] = True
    assert core.observe()[0, 4, 6:14].tolist() == [0] * 8 and not core.observe()[0, 3, 6:14].any()


@pytest.mark.parametrize("spread", [0.15, 3.0])
def test_the_object_sensor_over_its_grid_reads_what_every_pair_reads(spread):
    """With many robots and objects the object sensor measures only the objects in the grid
    cells round each robot: the same readings as measuring every pair (robots near objects,
    and robots outside the arena, whose cells are clamped to its edge)."""
    env = swarmenv.batched_env("terrain-scalable", robots=300, lifetime=10)
    env.reset(seed=0)
    core, cfg = env.core, env.config
    rng = np.random.default_rng(0)
    near = core.objects[0, rng.integers(0, core.objects.shape[1], 300)]
    core.pos = (near + rng.normal(0.0, spread, (300, 2)))[None]
    core.angle = rng.uniform(-math.pi, math.pi, (1, 300))
    rel = core.objects[:, None, :, :] - core.pos[:, :, None, :]
    gap = np.sqrt(rel[..., 0] ** 2 + rel[..., 1] ** 2) - SPEC.radius - cfg.terrain.object_diameter / 2
    bearing = np.arctan2(rel[..., 1], rel[..., 0]) - core.angle[..., None]
    bearing = (bearing + math.pi) % (2 * math.pi) - math.pi
    every = ((gap <= cfg.object_range) & (np.abs(bearing) <= cfg.object_cone)).any(-1)
    grid = core.object_ahead()
    if spread < 1:
        assert 10 < grid.sum() < 290
    else:
        assert (core.pos[0, :, 1] < 0).any() and grid.sum() > 0
    np.testing.assert_array_equal(grid, every)


def test_start_zone_config_and_layouts():
    batch = swarmenv.batched_env("terrain-basic", n_worlds=4, robots=8)
    obs = batch.reset(seed=5)
    pos, m = batch.core.pos, SPEC.radius + batch.config.start_margin
    assert ((pos[..., 0] >= T.start[0] + m) & (pos[..., 0] <= T.start[1] - m)).all()
    assert ((pos[..., 1] >= m) & (pos[..., 1] <= T.width - m)).all()
    assert np.median(np.abs(np.arctan2(obs[..., 5], obs[..., 4]))) < 0.3  # facing the light
    assert batch.config.lifetime == 60000 and obs.shape == (4, 8, 117)
    big = swarmenv.batched_env("terrain-scalable", robots=30)
    cfg = big.config.terrain
    assert (cfg.width, cfg.bridges, cfg.objects, big.config.lifetime) == (6.0, 3, 6, 15000)
    assert big.reset(seed=0).shape == (1, 30, 117) and big.core.objects.shape == (1, 6, 2)
    wide = swarmenv.parallel_env("terrain-basic", terrain={"gap": 0.3}, start_gap=0.1)
    assert wide.config.terrain.gap == 0.3 and wide.config.terrain.length == 8.0
    with pytest.raises(TypeError, match=r"unknown terrain env config key\(s\) 'robotz'"):
        swarmenv.parallel_env("terrain-basic", robotz=3)
    with pytest.raises(TypeError, match=r"unknown terrain config key\(s\) 'gapp'"):
        swarmenv.parallel_env("terrain-basic", terrain={"gapp": 0.3})
    with pytest.raises(ValueError, match="multiple of 10"):
        swarmenv.parallel_env("terrain-scalable", robots=15)
    with pytest.raises(ValueError, match="no room for 200 robots"):
        swarmenv.parallel_env("terrain-basic", robots=200).reset(seed=0)


def test_nan_actions_name_the_agent_and_rgb_array_draws_the_ground():
    env = swarmenv.parallel_env("terrain-basic", robots=4, render_mode="rgb_array")
    env.reset(seed=0)
    act = dict(zip(env.agents, _act(4), strict=True))
    act["robot_2"] = act["robot_2"].copy()
    act["robot_2"][13] = np.nan
    with pytest.raises(ValueError, match=r"robot_2: action 13 .*nan.*finite"):
        env.step(act)
    batch = swarmenv.batched_env("terrain-basic", robots=4)
    batch.reset(seed=0)
    with pytest.raises(ValueError, match=r"action 0 of world 0 robot 1 is nan"):
        batch.step(np.where(np.arange(4)[None, :, None] == 1, np.nan, _act(4)[None]))
    frame = env.render()
    assert frame.shape == (150, 600, 3) and frame.dtype == np.uint8  # 8 m × 2 m at 75 px/m

    def px(x: float, y: float) -> tuple[int, ...]:
        return tuple(int(v) for v in frame[round(150 - y * 75), round(x * 75)])

    assert px(T.gap_x + T.gap / 2, 1.0) == GROUND_RGB[HOLE]
    assert px(2.25, 0.3) == GROUND_RGB[HOLE]
    assert px(2.25, T.width / 2 - T.pipe_spacing / 2) == GROUND_RGB[PIPE]
    assert px(T.band_x + 0.15, 1.0) == GROUND_RGB[REFLECTIVE] and px(3.0, 1.0) == GROUND_RGB[FLOOR]
    assert px(1.96, T.width / 2 + T.pipe_spacing / 2) == GROUND_RGB[LEFT_BAR]
    assert px(OBJ[0], OBJ[1] + 0.05) == OBJECT_RGB
