"""Construction presets against the task's numbers, the layouts they sample, and the sensing fields."""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pytest

import swarmenv
from swarmenv.envs.construction.blocks import corners, square_gap, square_gaps
from swarmenv.envs.construction.config import PRESETS, make_config
from swarmenv.envs.construction.layout import Layout, sample_layout
from swarmenv.envs.construction.schema import LEVEL3_SCHEMA
from swarmenv.morphologies import Morphology, Sensor, get
from swarmenv.sensing.sensors import SensorParams


def _square_point_distance(xy, angle, size, point) -> float:
    c, s = math.cos(angle), math.sin(angle)
    dx, dy = point[0] - xy[0], point[1] - xy[1]
    lx, ly = abs(c * dx + s * dy) - size / 2, abs(-s * dx + c * dy) - size / 2
    return math.hypot(max(lx, 0.0), max(ly, 0.0))


def test_square_gaps_measure_each_pair_edge_to_edge_as_square_gap_does():
    rng = np.random.default_rng(3)
    size = 0.3
    xy, angle = rng.uniform(0, 2, (40, 2)), rng.uniform(-4, 4, 40)
    gaps = square_gaps(xy[0], angle[0], xy[1:], angle[1:], size)
    for k in range(1, 40):
        # the exact gap of disjoint squares: the nearest corner of either to the other
        ref = min(min(_square_point_distance(xy[k], angle[k], size, c)
                      for c in corners(xy[0], angle[0], size)),
                  min(_square_point_distance(xy[0], angle[0], size, c)
                      for c in corners(xy[k], angle[k], size)))
        assert gaps[k - 1] == square_gap(xy[0], angle[0], xy[k], angle[k], size)
        assert gaps[k - 1] == pytest.approx(ref, abs=1e-12)
    # flush squares side by side touch (gap 0); one side-length apart leaves a gap of one side
    assert square_gaps([0, 0], 0.0, [[size, 0], [2 * size, 0]], [0.0, 0.0], size) == \
        pytest.approx([0.0, size], abs=1e-12)


@pytest.mark.parametrize("preset", ["level1", "level3", "watson"])
def test_sample_layout_keeps_blocks_and_robots_apart_and_off_the_walls(preset: str):
    env = swarmenv.batched_env(f"construction-{preset}", n_worlds=1, morphology="sectors-3-r20")
    env.reset(seed=0)
    cfg = env.config
    # the walls as pymunk collides with them, not the arena's edges
    walls = [s for s in env.core.io.worlds[0].space.shapes if isinstance(s, pymunk.Segment)]
    assert len(walls) == 4

    def wall_gap(point) -> float:
        return min(w.point_query((float(point[0]), float(point[1]))).distance for w in walls)

    clear, r, size = cfg.placement_clearance, cfg.robot_radius, cfg.block_size
    eps = 1e-9
    for seed in range(40):
        lay = sample_layout(cfg, np.random.default_rng(seed))
        assert lay.robot_xy.shape == (cfg.n_robots, 2) and lay.block_xy.shape == (cfg.n_blocks, 2)
        d = np.hypot(*(lay.robot_xy[:, None] - lay.robot_xy[None]).transpose(2, 0, 1))
        np.fill_diagonal(d, np.inf)
        assert d.min() >= 2 * r + clear - eps
        for k, (xy, angle) in enumerate(zip(lay.block_xy, lay.block_angle, strict=True)):
            for m in range(k + 1, cfg.n_blocks):
                assert square_gap(xy, angle, lay.block_xy[m], lay.block_angle[m], size) >= clear - eps
            for p in lay.robot_xy:
                assert _square_point_distance(xy, angle, size, p) - r >= clear - eps
            # a square's nearest points to a straight wall are corners
            assert min(wall_gap(c) for c in corners(xy, angle, size)) >= clear - eps
        assert min(wall_gap(p) for p in lay.robot_xy) - r >= clear - eps
        if cfg.robot_area is not None:
            x0, y0, x1, y1 = cfg.robot_area
            assert (lay.robot_xy >= [x0 + r, y0 + r]).all() and (lay.robot_xy <= [x1 - r, y1 - r]).all()


def test_sample_layout_is_a_function_of_its_seed_and_types_come_in_order():
    cfg = PRESETS["level2"]
    a, b = (sample_layout(cfg, np.random.default_rng(3)) for _ in range(2))
    c = sample_layout(cfg, np.random.default_rng(4))
    for name in ("robot_xy", "robot_angle", "block_xy", "block_angle", "block_type"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.allclose(a.block_xy, c.block_xy) and not np.allclose(a.robot_xy, c.robot_xy)
    assert a.block_type.tolist() == [0] * 5 + [1] * 5 + [2] * 5


def test_level_presets_match_the_task():
    for name, counts, schema in (("level1", (15, 0, 0), None), ("level2", (5, 5, 5), None),
                                 ("level3", (5, 5, 5), LEVEL3_SCHEMA)):
        cfg = PRESETS[name]
        assert (cfg.n_a, cfg.n_b, cfg.n_c) == counts and cfg.schema == schema
        assert (cfg.width, cfg.height, cfg.dt, cfg.lifetime, cfg.n_robots) == (20, 20, 0.1, 1000, 15)
        assert (cfg.robot_radius, cfg.robot_mass, cfg.robot_speed) == (0.15, 0.7, 0.5)
        assert (cfg.wheel_base, cfg.robot_force, cfg.block_size) == (0.225, 5.0, 1.0)
        assert cfg.needs == (1, 2, 3) and cfg.connect_distance == 0.35 and cfg.max_zones == 3
        assert cfg.fitness == "construction" and cfg.robot_area is None


def test_watson_preset_matches_the_minimal_sensor_study():
    cfg = PRESETS["watson"]
    assert (cfg.width, cfg.height) == (100.0, 100.0)
    assert cfg.n_robots == 30 and cfg.lifetime == 120
    assert (cfg.n_a, cfg.n_b, cfg.n_c) == (10, 10, 0) and cfg.needs[:2] == (1, 2)
    assert cfg.schema is None and cfg.fitness == "watson"
    assert cfg.robot_speed * cfg.dt == pytest.approx(1.0)  # one unit a step at most
    # robots start in a central area, blocks anywhere
    x0, y0, x1, y1 = cfg.robot_area
    assert x0 < 50 < x1 and y0 < 50 < y1 and (x1 - x0) * (y1 - y0) < 0.25 * 100 * 100
    for n in (3, 6, 10):
        for r in (20, 50):
            m = get(f"sectors-{n}-r{r}")
            assert len(m) == n and all(s.range_m == r for s in m.sensors)


def test_a_watson_robot_moves_at_most_one_unit_a_step():
    env = swarmenv.batched_env("construction-watson", n_worlds=1, morphology="sectors-3-r20",
                               n_robots=3, n_a=1, n_b=1)
    robots = np.array([[50.0, 50.0], [40.0, 45.0], [60.0, 55.0]])
    env.reset(layouts=[Layout(robots, np.array([0.0, 2.0, -1.0]), np.array([[10.0, 10.0], [90.0, 90.0]]),
                              np.zeros(2), np.array([0, 1], np.int8))])
    step = []
    for _ in range(15):  # full drive on both wheels, nothing in the way
        before = env.core.robot_xy.copy()
        env.step(np.ones((1, 3, 2)))
        step.append(np.hypot(*(env.core.robot_xy - before)[0].T))
    step = np.array(step)
    assert step.max() <= 1.0 + 1e-9
    np.testing.assert_allclose(step[-5:], 1.0, atol=1e-6)  # and at top speed it moves one unit


def test_sensing_is_a_config_field_that_reaches_the_sensors():
    assert make_config("level3").sensing == SensorParams(ultrasonic_dead_zone=0.2, colour_step=0.2)
    m = Morphology("ranged", (Sensor("colour_ranged", 0),))
    lay = Layout(np.array([[10.0, 10.0]]), np.zeros(1), np.array([[11.65, 10.0]]), np.zeros(1),
                 np.array([2], np.int8))  # a C block 1 m ahead
    values = []
    for step in (0.2, 0.1):
        env = swarmenv.batched_env("construction-level2", n_worlds=1, morphology=m, n_robots=1,
                                   n_a=0, n_b=0, n_c=1, sensing=SensorParams(colour_step=step))
        values.append(float(env.reset(layouts=[lay])[0, 0, 0]))
    assert values == pytest.approx([0.6, 0.3])
    with pytest.raises(TypeError, match="SensorParams"):
        make_config("level3", sensing={"colour_step": 0.1})
    with pytest.raises(ValueError, match="wall_radius"):
        make_config("level3", wall_radius=-0.1)
