"""The three-task arena's floor: features where the paper puts them, ground sensors, the light."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from swarmenv.sim.ground import FLOOR, HOLE, LEFT_BAR, PIPE, REFLECTIVE, RIGHT_BAR, GroundMap, clip_to_disc
from swarmenv.sim.sbot import SBotSpec
from swarmenv.sim.terrain import (
    build_terrain,
    light_bearing,
    make_world,
    object_friction,
    scalable_config,
)

T = build_terrain()
CFG = T.config


def code(x: float, y: float) -> int:
    return int(T.ground.ground_at(np.array([x, y])))


def test_the_basic_arena_has_the_papers_features_in_order():
    assert (CFG.length, CFG.width) == (8.0, 2.0)
    ys = np.linspace(0.005, 1.995, 50)
    along = lambda x: T.ground.ground_at(np.stack([np.full_like(ys, x), ys], -1))  # noqa: E731
    # start zone, then the 50 cm bridged hole across the whole width, reflective floor on both sides
    assert (along(0.5) == FLOOR).all()
    assert (along(1.85) == REFLECTIVE).all()
    pipes = (along(2.25) == PIPE)
    assert pipes.any() and ((along(2.25) == HOLE) | pipes).all()
    assert code(1.999, 0.3) == REFLECTIVE and code(2.0, 0.3) == HOLE
    assert code(2.499, 0.3) == HOLE and code(2.5, 0.3) == REFLECTIVE
    assert (along(2.65) == REFLECTIVE).all() and (along(3.0) == FLOOR).all()
    # the 22 cm gap across the whole width
    assert code(3.999, 1.0) == FLOOR and code(4.0, 1.0) == HOLE
    assert code(4.219, 1.0) == HOLE and code(4.22, 1.0) == FLOOR
    assert (along(4.11) == HOLE).all()
    # the 30 cm reflective band, the objects just in front of it
    assert code(5.999, 1.0) == FLOOR and (along(6.15) == REFLECTIVE).all()
    assert code(6.299, 1.0) == REFLECTIVE and code(6.3, 1.0) == FLOOR
    np.testing.assert_allclose(T.objects, [[5.9, 0.5], [5.9, 1.5]])
    assert CFG.object_diameter == 0.2 and CFG.objects == 2
    # the light beyond the right end, half-way across; robots start at the left
    np.testing.assert_allclose(T.light, [9.0, 1.0])
    assert T.start == (0.1, 0.0, 1.0, 2.0)


def test_the_bridge_has_two_8cm_pipes_17_5cm_apart_with_a_bar_code_before_each():
    ends, radius = T.ground.pipe_ends, T.ground.pipe_radius
    assert ends.shape == (2, 2, 2)
    np.testing.assert_allclose(radius, [0.04, 0.04])
    np.testing.assert_allclose(ends[:, :, 0], [[2.0, 2.5], [2.0, 2.5]])  # spanning the hole
    left, right = ends[:, 0, 1]
    assert left - right == pytest.approx(0.175)
    assert (left + right) / 2 == pytest.approx(1.0)
    # over the hole the pipe covers its 8 cm, hole beside it
    assert code(2.25, left + 0.039) == PIPE and code(2.25, left + 0.041) == HOLE
    assert code(2.25, right - 0.039) == PIPE and code(2.25, right - 0.041) == HOLE
    assert code(2.25, 1.0) == HOLE  # between the pipes
    # the left pipe is on the left of a robot heading for the light: larger y
    assert code(1.96, left) == LEFT_BAR and code(1.96, right) == RIGHT_BAR
    assert code(1.919, left) == REFLECTIVE and code(1.96, 1.0) == REFLECTIVE
    assert code(1.96, left + 0.051) == REFLECTIVE


def test_the_ground_sensors_read_front_back_left_right_at_the_rim():
    r = SBotSpec().radius
    assert CFG.ground_reach == r
    pos = np.array([[[1.96, 1.0], [1.96, 1.0], [3.95, 1.0], [3.95, 1.0]]])
    angle = np.array([[0.0, math.pi / 2, 0.0, math.pi]])
    got = T.ground.sensors(pos, angle, CFG.ground_reach)
    assert got.shape == (1, 4, 4)
    np.testing.assert_array_equal(got[0], [
        [HOLE, REFLECTIVE, LEFT_BAR, RIGHT_BAR],   # facing the light between the bar codes
        [LEFT_BAR, RIGHT_BAR, REFLECTIVE, HOLE],   # turned left
        [HOLE, FLOOR, FLOOR, FLOOR],               # 5 cm before the gap: the front sensor sees it
        [FLOOR, HOLE, FLOOR, FLOOR],               # backing towards it
    ])
    # 1 cm further from the gap the front sensor is over floor again
    assert T.ground.sensors(np.array([3.94, 1.0]), 0.0, r)[0] == FLOOR


def test_the_sensor_cache_keeps_the_codes_of_robots_that_stand_and_reads_the_others_anew():
    from swarmenv.sim.ground import SensorCache

    rng = np.random.default_rng(3)
    pos, angle = rng.uniform([1.5, 0.2], [4.5, 1.8], (2, 300, 2)), rng.uniform(-math.pi, math.pi, (2, 300))
    cache = SensorCache()
    for _ in range(20):
        got = T.ground.sensors(pos, angle, CFG.ground_reach, cache=cache)
        np.testing.assert_array_equal(got, T.ground.sensors(pos, angle, CFG.ground_reach))
        with pytest.raises(ValueError):
            got[0, 0, 0] = HOLE  # the cache's own copy: read-only
        moving = rng.random((2, 300)) < 0.3
        pos[moving] += rng.normal(0, 0.05, (moving.sum(), 2))
        angle[rng.random((2, 300)) < 0.1] += 0.5
    assert 0.4 * 20 * 600 < cache.reused < 0.7 * 20 * 600  # the robots that stood
    other = T.ground.sensors(pos[:1], angle[:1], CFG.ground_reach, cache=cache)  # another swarm
    np.testing.assert_array_equal(other, T.ground.sensors(pos[:1], angle[:1], CFG.ground_reach))


def test_light_bearing_is_relative_to_the_heading():
    pos = np.array([[1.0, 1.0], [1.0, 1.0], [8.0, 0.0], [8.0, 2.0], [1.0, 1.0]])
    angle = np.array([0.0, math.pi / 2, 0.0, 0.0, math.pi])
    got = light_bearing(pos, angle, T.light)
    np.testing.assert_allclose(got, [0.0, -math.pi / 2, math.pi / 4, -math.pi / 4, -math.pi], atol=1e-12)
    assert ((got >= -math.pi) & (got < math.pi)).all()


def test_regions_paint_in_order_and_pipes_end_square():
    g = GroundMap(2.0, 1.0, [(REFLECTIVE, (0.0, 0.0, 1.0, 1.0)), (HOLE, (0.5, 0.0, 1.5, 1.0))],
                  [((0.5, 0.5), (1.5, 0.5), 0.1)])
    pts = np.array([[0.25, 0.2], [0.75, 0.2], [1.75, 0.2], [1.0, 0.54], [0.49, 0.5], [1.51, 0.5]])
    np.testing.assert_array_equal(g.ground_at(pts), [REFLECTIVE, HOLE, FLOOR, PIPE, REFLECTIVE, FLOOR])
    with pytest.raises(ValueError, match="x0 < x1"):
        GroundMap(1.0, 1.0, [(HOLE, (0.5, 0.0, 0.5, 1.0))])


def test_on_pipe_is_pipe_distance_at_most_zero_for_points_near_and_far():
    """ground_at finds pipe strips through per-pipe boxes; the answer is pipe_distance's."""
    rng = np.random.default_rng(2)
    pipes = []
    for _ in range(60):
        a = rng.uniform(0.0, 6.0, 2)
        b = a + (rng.uniform(-1.0, 1.0, 2) if len(pipes) % 2 else np.array([rng.uniform(0.1, 0.5), 0.0]))
        pipes.append((tuple(a), tuple(b), rng.uniform(0.01, 0.08)))
    ground = GroundMap(7.0, 7.0, pipes=pipes)
    ends = ground.pipe_ends
    along = rng.uniform(-0.05, 1.05, (3000, 1))
    k = rng.integers(0, len(pipes), 3000)
    near = ends[k, 0] + along * (ends[k, 1] - ends[k, 0]) + rng.normal(0.0, 0.04, (3000, 2))
    points = np.concatenate([near, rng.uniform(0.0, 7.0, (3000, 2))]).reshape(-1, 4, 2)
    want = ground.pipe_distance(points) <= 0.0
    assert 0.1 < want.mean() < 0.6
    np.testing.assert_array_equal(ground.on_pipe(points), want)
    np.testing.assert_array_equal(ground.ground_at(points) == PIPE, want)  # through the pipes' grid
    assert not GroundMap(7.0, 7.0, pipes=pipes[:1]).on_pipe(np.array([[6.9, 6.9]])).any()


def _random_regions(rng, n: int):
    regions = []
    for _ in range(n):
        x0, y0 = rng.uniform(0.0, 6.0, 2).round(2)  # on a 1 cm lattice: points land on sides
        w, h = rng.uniform(0.01, 1.5, 2).round(2) + 0.01
        regions.append((int(rng.integers(1, 5)), (x0, y0, x0 + w, y0 + h)))
    return regions


def test_the_grid_paints_what_painting_every_region_in_order_paints():
    """ground_at looks up each point's grid cell; the answer is that of painting every region
    over every point in order (later over earlier), sides and corners included."""
    rng = np.random.default_rng(5)
    regions = _random_regions(rng, 300)
    ground = GroundMap(7.5, 7.5, regions)
    pts = np.concatenate([rng.uniform(-0.5, 8.0, (4000, 2)), rng.integers(-20, 760, (4000, 2)) / 100,
                          [[np.nan, 1.0], [np.inf, 2.0], [1.0, -np.inf], [1.0, 1.0]]]).reshape(-1, 3, 2)
    want = np.full(pts.shape[:-1], FLOOR, dtype=np.int8)
    for c, (x0, y0, x1, y1) in regions:
        x, y = pts[..., 0], pts[..., 1]
        want[(x >= x0) & (x < x1) & (y >= y0) & (y < y1)] = c
    got = ground.ground_at(pts)
    assert got.shape == want.shape and got.dtype == np.int8
    np.testing.assert_array_equal(got, want)
    assert len(np.unique(want)) == 5  # every code shows, floor too


def test_near_hole_is_hole_distance_below_the_reach():
    rng = np.random.default_rng(6)
    regions = [(HOLE, r) for _, r in _random_regions(rng, 120)]
    ground = GroundMap(7.5, 7.5, regions)
    pts = np.concatenate([rng.uniform(-0.5, 8.0, (6000, 2)), rng.integers(-20, 760, (3000, 2)) / 100])
    for reach in (0.058, 0.3):
        want = ground.hole_distance(pts) < reach
        assert 0.05 < want.mean() < 0.95
        np.testing.assert_array_equal(ground.near_hole(pts.reshape(-1, 3, 2), reach),
                                      want.reshape(-1, 3))
    assert not GroundMap(1.0, 1.0).near_hole(pts, 0.1).any()


def test_clip_to_disc_gives_the_chord_inside_each_disc():
    a, b = np.array([[0.0, 0.0], [0.0, 1.0]]), np.array([[2.0, 0.0], [2.0, 1.0]])
    ends, meets = clip_to_disc(a, b, np.array([[1.0, 0.0], [1.95, 0.3]]), 0.5)
    np.testing.assert_allclose(ends[0, 0], [[0.5, 0.0], [1.5, 0.0]])
    np.testing.assert_allclose(ends[1, 0], [[1.95 - 0.4, 0.0], [2.0, 0.0]])  # clipped at b
    np.testing.assert_array_equal(meets, [[True, False], [True, False]])


def test_the_scalable_arena_is_n_over_5_wide_with_n_over_10_bridges_and_n_over_5_objects():
    # the basic arena is the case n = 10, lit by a row of lights
    assert scalable_config(10) == dataclasses.replace(CFG, light_line=True)
    t = build_terrain(scalable_config(50))
    assert (t.config.length, t.config.width) == (8.0, 10.0)
    np.testing.assert_allclose(t.bridges, np.arange(5) * 2.0 + 1.0)
    assert t.ground.pipe_ends.shape == (10, 2, 2)
    np.testing.assert_allclose(t.objects[:, 1], np.arange(10) + 0.5)
    assert (t.ground.ground_at(np.array([[1.96, y + s * 0.0875] for y in t.bridges for s in (1, -1)]))
            == np.tile([LEFT_BAR, RIGHT_BAR], 5)).all()
    np.testing.assert_allclose(t.light, [9.0, 5.0])
    pos = np.array([[[0.5, 0.3], [7.0, 9.9]]])  # the row of lights: straight ahead of each robot
    np.testing.assert_allclose(t.light_for(pos), [[[9.0, 0.3], [9.0, 9.9]]])
    np.testing.assert_allclose(build_terrain(CFG).light_for(pos), [9.0, 1.0])
    np.testing.assert_allclose(light_bearing(pos, np.zeros((1, 2)), t.light_for(pos)), 0.0)
    for bad in (0, 15, 10.0):
        with pytest.raises(ValueError, match="multiple of 10"):
            scalable_config(bad)


def test_the_config_rejects_features_out_of_order_or_too_crowded():
    with pytest.raises(ValueError, match="gap"):
        dataclasses.replace(CFG, gap_x=2.6)
    with pytest.raises(ValueError, match="do not fit"):
        dataclasses.replace(CFG, bridges=12)
    with pytest.raises(ValueError, match="non-negative number"):
        dataclasses.replace(CFG, gap=-0.1)


def test_objects_are_round_bodies_held_by_ground_friction_between_3_and_4_robots():
    bot = SBotSpec()
    assert object_friction(CFG, bot) == pytest.approx(3.5 * bot.drive_force)
    world = make_world(T, bot)
    assert len(world.blocks) == 2
    body = world.blocks[0]
    (shape,) = body.shapes
    assert shape.radius == pytest.approx(0.1) and tuple(body.position) == pytest.approx((5.9, 0.5))
    forces = sorted(j.max_force for j in body.constraints)
    assert forces == pytest.approx([14.0 * CFG.object_torque_arm, 14.0])
