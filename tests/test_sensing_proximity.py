"""Tests for the proximity ring's cone kernel: a slow reference on random scenes, and hand cases."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmenv.sensing.geometry import _ref_cone_distance
from swarmenv.sensing.proximity import cone_proximity

R = 0.058
REACH = 0.15


def reference(pos, angle, radius, reach, arena, sectors=8, present=None, circles=None,
              circle_radius=0.0, reflectivity=1.0, wall_inset=0.0) -> np.ndarray:
    """Plain-Python loops over robots, sectors and shapes, with geometry's reference distance."""
    pos, angle = np.asarray(pos, float), np.asarray(angle, float)
    n_worlds, n_robots = angle.shape
    width, height = arena if isinstance(arena, tuple) else (arena, arena)
    present = np.ones(angle.shape, bool) if present is None else np.asarray(present, bool)
    circles = np.zeros((n_worlds, 0, 2)) if circles is None else np.asarray(circles, float)
    out = np.zeros((n_worlds, n_robots, sectors))
    w = 2 * math.pi / sectors
    for b in range(n_worlds):
        shapes = [(("circle", *pos[b, j], radius), reach, j)
                  for j in range(n_robots) if present[b, j]]
        shapes += [(("circle", *c, circle_radius), reflectivity * reach, -1) for c in circles[b]]
        shapes += [(("halfplane", nx, ny, c), reach, -1)
                   for nx, ny, c in ((1.0, 0.0, width - wall_inset), (0.0, 1.0, height - wall_inset),
                                     (-1.0, 0.0, -wall_inset), (0.0, -1.0, -wall_inset))]
        for i in range(n_robots):
            if not present[b, i]:
                continue
            for s in range(sectors):
                for shape, rr, owner in shapes:
                    if owner == i:
                        continue
                    d = _ref_cone_distance(shape, *pos[b, i], angle[b, i] + s * w, w / 2,
                                           sectors == 1, radius)
                    out[b, i, s] = max(out[b, i, s], min(max(1 - d / rr, 0.0), 1.0))
    return out


@st.composite
def scenes(draw):
    n_worlds = draw(st.integers(1, 2))
    n_robots = draw(st.integers(1, 6))
    side = draw(st.floats(0.4, 1.2))
    coord = st.floats(-0.05, side + 0.05, allow_nan=False)
    pos = np.array(draw(st.lists(st.tuples(coord, coord), min_size=n_worlds * n_robots,
                                 max_size=n_worlds * n_robots))).reshape(n_worlds, n_robots, 2)
    angle = np.array(draw(st.lists(st.floats(-7.0, 7.0), min_size=n_worlds * n_robots,
                                   max_size=n_worlds * n_robots))).reshape(n_worlds, n_robots)
    present = np.array(draw(st.lists(st.booleans(), min_size=n_worlds * n_robots,
                                     max_size=n_worlds * n_robots))).reshape(n_worlds, n_robots)
    k = draw(st.integers(0, 3))
    circles = np.array(draw(st.lists(st.tuples(coord, coord), min_size=n_worlds * k,
                                     max_size=n_worlds * k))).reshape(n_worlds, k, 2)
    return dict(pos=pos, angle=angle, radius=R, reach=REACH, arena=(side, draw(st.floats(0.4, 1.2))),
                sectors=draw(st.sampled_from([8, 8, 8, 1, 2, 3, 5, 12])), present=present,
                circles=circles, circle_radius=draw(st.floats(0.0, 0.15)),
                reflectivity=draw(st.floats(0.5, 2.0)), wall_inset=draw(st.floats(0.0, 0.05)))


@settings(max_examples=150, deadline=None)
@given(scenes())
def test_kernel_matches_the_slow_reference_on_random_scenes(scene):
    np.testing.assert_allclose(cone_proximity(**scene), reference(**scene), rtol=0, atol=1e-9)


def _sampled(pos, angle, others, reach, sectors=8, n=20000):
    """Readings of one robot from densely sampled rims of circles (x, y, radius): approximate."""
    out = np.zeros(sectors)
    w = 2 * math.pi / sectors
    phi = np.linspace(0, 2 * math.pi, n, endpoint=False)
    for cx, cy, rc in others:
        pts = np.stack([cx + rc * np.cos(phi), cy + rc * np.sin(phi)], -1) - pos
        gap = np.linalg.norm(pts, axis=1) - R
        sector = np.floor((np.arctan2(pts[:, 1], pts[:, 0]) - angle + w / 2) / w).astype(int) % sectors
        for s in range(sectors):
            if (sector == s).any():
                out[s] = max(out[s], np.clip(1 - gap[sector == s].min() / reach, 0, 1))
    return out


def test_kernel_agrees_with_sampled_rims():
    rng = np.random.default_rng(3)
    for _ in range(20):
        others = [(*rng.uniform(0.2, 0.8, 2), rc) for rc in (R, R, 0.1)]
        pos, angle = rng.uniform(0.3, 0.7, 2), rng.uniform(-math.pi, math.pi)
        if any(math.dist(pos, o[:2]) <= o[2] for o in others):
            continue
        xy = np.array([[pos, others[0][:2], others[1][:2]]])
        got = cone_proximity(xy, np.array([[angle, 0.0, 0.0]]), R, REACH, 50.0,
                             circles=[others[2][:2]], circle_radius=0.1)[0, 0]
        np.testing.assert_allclose(got, _sampled(pos, angle, others, REACH), atol=2e-3)


def _one(others_at, heading=0.0, **kw):
    """Robot 0 at (1, 1) heading ``heading`` with robots at (bearing, rim-to-rim gap) around it."""
    xy = [(1.0, 1.0)] + [(1.0 + (2 * R + g) * math.cos(a), 1.0 + (2 * R + g) * math.sin(a))
                         for a, g in others_at]
    return cone_proximity(np.array([xy]), np.full((1, len(xy)), heading), R, REACH, 2.0, **kw)


def test_a_robot_touching_at_70_degrees_reads_in_the_sectors_its_body_overlaps():
    prox = _one([(math.radians(70), 0.0)])[0, 0]
    assert prox[2] == pytest.approx(1.0)  # its centre's sector, in contact
    assert prox[1] > 0.9  # its body reaches well into the 22.5°–67.5° cone
    assert prox[[0, 3, 4, 5, 6, 7]].tolist() == [0] * 6
    # with the heading turned, the same robot is seen in the sectors of its new bearings
    turned = _one([(math.radians(70), 0.0)], heading=math.radians(45))[0, 0]
    assert turned[0] > 0.9 and turned[1] == pytest.approx(1.0)


def test_a_robot_ahead_reads_linearly_in_its_gap_and_vanishes_beyond_range():
    for gap in (0.0, 0.03, 0.1, 0.149):
        assert _one([(0.0, gap)])[0, 0, 0] == pytest.approx(1 - gap / REACH, abs=1e-9)
    assert not _one([(0.0, 0.151)])[0, 0].any()
    # seen in the side sectors only near enough for its body to reach into their cones
    near, far = _one([(0.0, 0.02)])[0, 0], _one([(0.0, 0.14)])[0, 0]
    assert near[1] > 0 and near[7] == pytest.approx(near[1]) and far[1] == far[7] == 0


def test_a_fallen_robot_is_invisible_and_reads_nothing():
    seen = _one([(0.0, 0.02), (math.pi, 0.05)])
    gone = _one([(0.0, 0.02), (math.pi, 0.05)], present=[[True, False, True]])
    assert seen[0, 0, 0] > 0 and gone[0, 0, 0] == 0 and gone[0, 0, 4] == seen[0, 0, 4]
    assert not gone[0, 1].any() and gone[0, 2, 0] == seen[0, 2, 0] > 0  # robot 0 still seen


def test_an_object_ahead_reads_in_sector_0_at_least_as_high_as_a_robot():
    ro = 0.1
    obj = [(1.0 + R + 0.05 + ro, 1.0)]
    base = cone_proximity(np.array([[(1.0, 1.0)]]), np.zeros((1, 1)), R, REACH, 2.0,
                          circles=obj, circle_radius=ro)[0, 0]
    robot = _one([(0.0, 0.05)])[0, 0]
    assert base[0] == pytest.approx(robot[0]) and base[0] == pytest.approx(1 - 0.05 / REACH)
    assert base[1] > 0 == robot[1]  # the bigger body reaches into the side cones
    shiny = cone_proximity(np.array([[(1.0, 1.0)]]), np.zeros((1, 1)), R, REACH, 2.0,
                           circles=obj, circle_radius=ro, reflectivity=2.0)[0, 0]
    assert shiny[0] == pytest.approx(1 - 0.05 / (2 * REACH)) and shiny[0] > base[0]
    assert cone_proximity(np.array([[(1.0, 1.0)]]), np.zeros((1, 1)), R, REACH, 2.0,
                          circles=[(1.0 + R + 0.2 + ro, 1.0)], circle_radius=ro)[0, 0, 0] == 0


def test_walls_read_at_their_surfaces_in_every_sector_they_reach():
    # 5 cm from the +x wall's surface, 2 cm inside the arena's edge
    x = 2.0 - 0.02 - R - 0.05
    prox = cone_proximity(np.array([[(x, 1.0)]]), np.zeros((1, 1)), R, REACH, 2.0, wall_inset=0.02)[0, 0]
    assert prox[0] == pytest.approx(1 - 0.05 / REACH)
    # the cone at 45° meets the wall at a slant: the ray along its edge at 22.5° does
    assert prox[1] == pytest.approx(1 - ((R + 0.05) / math.cos(math.radians(22.5)) - R) / REACH)
    assert prox[2:7].tolist() == [0] * 5 and prox[7] == pytest.approx(prox[1])
    rect = cone_proximity(np.array([[(4.0, 2.0 - R - 0.05)]]), np.zeros((1, 1)), R, REACH, (8.0, 2.0))
    assert rect[0, 0, 2] == pytest.approx(1 - 0.05 / REACH) and rect[0, 0, 0] == 0


def test_batches_broadcast_circles_and_bad_shapes_are_refused():
    xy = np.array([[(0.5, 0.5)], [(1.0, 1.0)]])
    both = cone_proximity(xy, np.zeros((2, 1)), R, REACH, 2.0, circles=[(1.2, 1.0)], circle_radius=0.05)
    assert both[0, 0].sum() == 0 and both[1, 0, 0] > 0
    with pytest.raises(ValueError, match="pos must be"):
        cone_proximity(np.zeros((2, 2)), np.zeros(2), R, REACH, 2.0)
    with pytest.raises(ValueError, match="circles must be"):
        cone_proximity(xy, np.zeros((2, 1)), R, REACH, 2.0, circles=np.zeros((2, 1, 3)))
    with pytest.raises(ValueError, match="sectors"):
        cone_proximity(xy, np.zeros((2, 1)), R, REACH, 2.0, sectors=0)


def test_large_batches_run_threaded_with_the_same_readings(monkeypatch):
    from swarmenv.sensing import proximity

    rng = np.random.default_rng(5)
    pos, angle = rng.uniform(0.0, 1.0, (48, 12, 2)), rng.uniform(-4.0, 4.0, (48, 12))
    kw = dict(present=rng.random((48, 12)) > 0.1, circles=rng.uniform(0.0, 1.0, (48, 2, 2)),
              circle_radius=0.1, reflectivity=1.5, wall_inset=0.05)
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has one thread here")
    ran = []
    kernel = proximity._parallel
    monkeypatch.setattr(proximity, "_parallel", lambda *a: ran.append(1) or kernel(*a))
    numba.set_num_threads(2)
    threaded = cone_proximity(pos, angle, R, REACH, 1.0, **kw)
    assert angle.size >= proximity._PARALLEL_ROWS and threaded.any() and ran == [1]
    numba.set_num_threads(1)  # one thread: the serial kernel (no runtime), the same readings
    serial = cone_proximity(pos, angle, R, REACH, 1.0, **kw)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    assert ran == [1]
    np.testing.assert_array_equal(serial, threaded)
    monkeypatch.setattr(proximity, "_PARALLEL_ROWS", 10**9)
    np.testing.assert_array_equal(cone_proximity(pos, angle, R, REACH, 1.0, **kw), threaded)
    np.testing.assert_allclose(threaded[:2], reference(pos[:2], angle[:2], R, REACH, 1.0,
                                                       present=kw["present"][:2], circles=kw["circles"][:2],
                                                       circle_radius=0.1, reflectivity=1.5,
                                                       wall_inset=0.05), atol=1e-9)


def test_above_the_grid_threshold_each_robot_reads_what_comparing_every_robot_reads(monkeypatch):
    """Above 32 robots a world only the robots of the grid cells round each robot are folded
    in: the same readings bit for bit, crowded, spread out, beyond the walls and absent."""
    from swarmenv.sensing import proximity

    rng = np.random.default_rng(11)
    n = 200
    pos = np.concatenate([rng.uniform(0.0, 2.0, (2, n // 2, 2)),  # crowded: most read something
                          rng.uniform(-0.3, 6.3, (2, n // 2, 2))], 1)
    angle = rng.uniform(-np.pi, np.pi, (2, n))
    present = rng.random((2, n)) < 0.9
    kw = dict(present=present, circles=rng.uniform(0.0, 6.0, (7, 2)), circle_radius=0.1,
              reflectivity=1.5)
    grid = cone_proximity(pos, angle, R, REACH, (6.0, 4.0), **kw)
    monkeypatch.setattr(proximity, "_GRID_ABOVE", 10**9)
    every = cone_proximity(pos, angle, R, REACH, (6.0, 4.0), **kw)
    np.testing.assert_array_equal(grid, every)
    assert (grid > 0).any(-1).mean() > 0.5 and not grid[~present].any()


def test_the_cache_gives_the_readings_computed_afresh_while_robots_and_circles_move():
    """Step after step some robots stand, some creep or jump (out of a neighbour's reach, or
    into it), some fall or come back, circles move: the cached readings are those computed
    without a cache, bit for bit, and robots round which nothing moved are reused."""
    from swarmenv.sensing.proximity import ProximityCache

    rng = np.random.default_rng(21)
    b, n = 2, 120
    pos, angle = rng.uniform(0.0, 2.0, (b, n, 2)), rng.uniform(-np.pi, np.pi, (b, n))
    present = np.ones((b, n), dtype=bool)
    circles = rng.uniform(0.0, 2.0, (b, 6, 2))
    cache = ProximityCache()
    for _ in range(40):
        kw = dict(present=present, circles=circles, circle_radius=0.1, reflectivity=1.5, wall_inset=0.05)
        cached = cone_proximity(pos, angle, R, REACH, (3.0, 2.0), cache=cache, **kw)
        np.testing.assert_array_equal(cached, cone_proximity(pos, angle, R, REACH, (3.0, 2.0), **kw))
        with pytest.raises(ValueError):
            cached[0, 0, 0] = 0.5  # the cache's own copy: read-only
        creep = rng.random((b, n)) < 0.01
        pos[creep] += rng.normal(0, 0.01, (creep.sum(), 2))
        angle[rng.random((b, n)) < 0.01] += 0.1
        jump = rng.random((b, n)) < 0.004
        pos[jump] = rng.uniform(0.0, 2.0, (jump.sum(), 2))
        present = present ^ (rng.random((b, n)) < 0.003)
        circles = circles.copy()
        circles[rng.random((b, 6)) < 0.05] += 0.05
        hop = rng.random((b, 6)) < 0.03  # away from the robots it was beside, or to others
        circles[hop] = rng.uniform(0.0, 2.0, (hop.sum(), 2))
    assert cache.reused > 0.1 * 40 * b * n
