"""Tests for the cone-sensor geometry kernel, its slow reference, and block contacts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmenv.sensing.geometry import (
    KIND_BLOCK_A,
    KIND_BLOCK_B,
    KIND_BLOCK_C,
    KIND_NONE,
    KIND_ROBOT,
    KIND_WALL,
    MASK_FREE_BLOCK,
    MASK_ROBOT,
    MASK_WALL,
    MASK_ZONE_BLOCK,
    SIDE_DOWN,
    SIDE_LEFT,
    SIDE_NONE,
    SIDE_RIGHT,
    SIDE_UP,
    cone_query,
    cone_query_reference,
    touching,
)

R_ROBOT = 0.25
BLOCK = 0.5
ALL = MASK_FREE_BLOCK | MASK_ZONE_BLOCK | MASK_ROBOT | MASK_WALL
NO_WALL = ALL & ~MASK_WALL
IMPLS = pytest.mark.parametrize("impl", [cone_query, cone_query_reference],
                                ids=["kernel", "reference"])


def query(impl, robots, sensors, blocks=(), active=None, size=(10.0, 10.0), wall_inset=0.0):
    """One-world scene: robots (x, y, angle), blocks (x, y, angle, state, type, need),
    sensors (bearing, range, fov, mask). Returns outputs with the world axis dropped."""
    robots = np.asarray(robots, float).reshape(-1, 3)
    blocks = np.asarray(blocks, float).reshape(-1, 6)
    sensors = np.asarray(sensors, float).reshape(-1, 4)
    act = np.ones(len(robots), bool) if active is None else np.asarray(active, bool)
    out = impl(robots[None, :, :2], robots[None, :, 2], act[None], R_ROBOT,
               blocks[None, :, :2], blocks[None, :, 2], blocks[None, :, 3].astype(np.int8),
               blocks[None, :, 4].astype(np.int8), blocks[None, :, 5].astype(np.int32), BLOCK,
               size[0], size[1], sensors[:, 0], sensors[:, 1], sensors[:, 2],
               sensors[:, 3].astype(np.int32), wall_inset=wall_inset)
    return tuple(o[0] for o in out)


@IMPLS
def test_block_straight_ahead(impl):
    robots = [(5.0, 5.0, 0.0), (2.0, 8.0, math.pi / 2), (1.0, 1.0, math.pi / 4)]
    blocks = [(7.0, 5.0, 0.0, 1, 1, 2),  # B, face on
              (2.0, 9.0, 0.3, 1, 2, 1),  # C, slanted, sensed by the robot facing +y
              (3.0, 3.0, math.pi / 2, 1, 0, 1)]  # A, corner pointing at the diagonal robot
    dist, kind, *_ = query(impl, robots, [(0.0, 5.0, 0.3, MASK_FREE_BLOCK)], blocks)
    assert dist[0, 0] == pytest.approx(2.0 - 0.25 - R_ROBOT, abs=1e-12)
    assert kind[0, 0] == KIND_BLOCK_B
    assert kind[1, 0] == KIND_BLOCK_C
    assert dist[2, 0] == pytest.approx(2.0 * math.sqrt(2) - 0.25 * math.sqrt(2) - R_ROBOT)
    assert kind[2, 0] == KIND_BLOCK_A


@IMPLS
@pytest.mark.parametrize("flip", [1.0, -1.0], ids=["left-ray", "right-ray"])
def test_cone_edge_uses_boundary_ray(impl, flip):
    half = 0.25
    sensors = [(0.0, 5.0, 2 * half, MASK_FREE_BLOCK), (0.0, 5.0, 2 * math.pi, MASK_FREE_BLOCK)]
    # bottom edge 0.5 above the robot: the boundary ray enters it at x ≈ 6.96 < 7.25
    inside = [(7.0, 5.0 + flip * 0.75, 0.0, 1, 0, 1)]
    dist, kind, *_ = query(impl, [(5.0, 5.0, 0.0)], sensors, inside)
    assert kind[0, 0] == KIND_BLOCK_A
    assert dist[0, 0] == pytest.approx(0.5 / math.sin(half) - R_ROBOT, abs=1e-12)
    assert dist[0, 1] == pytest.approx(math.hypot(1.75, 0.5) - R_ROBOT, abs=1e-12)
    assert dist[0, 0] > dist[0, 1] + 0.1
    # 0.1 further out the ray passes below the block's far corner
    outside = [(7.0, 5.0 + flip * 0.85, 0.0, 1, 0, 1)]
    dist, kind, _, need, free = query(impl, [(5.0, 5.0, 0.0)], sensors, outside)
    assert kind[0, 0] == KIND_NONE and dist[0, 0] == np.inf
    assert need[0, 0] == 0 and free[0, 0] == 0
    assert kind[0, 1] == KIND_BLOCK_A


@IMPLS
@pytest.mark.parametrize("flip", [1.0, -1.0], ids=["left-ray", "right-ray"])
def test_reflex_cone(impl, flip):
    # fov 4 > π: the cone is non-convex; its boundary rays are at ±2 rad
    sensors = [(0.0, 10.0, 4.0, NO_WALL), (0.0, 10.0, 2 * math.pi, NO_WALL)]
    # block whose nearest corner (4, 5±2) lies at 2.03 rad, just outside; the ray enters x = 4
    blocks = [(3.75, 5.0 + flip * 2.25, 0.0, 1, 2, 1)]
    dist, kind, *_ = query(impl, [(5.0, 5.0, 0.0)], sensors, blocks, size=(20.0, 20.0))
    assert kind[0, 0] == KIND_BLOCK_C
    assert dist[0, 0] == pytest.approx(1.0 / abs(math.cos(2.0)) - R_ROBOT, abs=1e-12)
    assert dist[0, 1] == pytest.approx(math.sqrt(5.0) - R_ROBOT, abs=1e-12)
    # a robot straight behind is only in the full circle
    robots = [(5.0, 5.0, 0.0), (3.0, 5.0, 0.0)]
    dist, kind, seen, *_ = query(impl, robots, sensors, size=(20.0, 20.0))
    assert seen[0].tolist() == [0, 1]
    assert kind[0].tolist() == [KIND_NONE, KIND_ROBOT]
    assert dist[0, 1] == pytest.approx(2.0 - 2 * R_ROBOT)
    # ...while one in front and one at 1.9 rad are both in the reflex cone
    robots = [(5.0, 5.0, 0.0), (7.0, 5.0, 0.0), (5 + 2 * math.cos(1.9), 5 + 2 * math.sin(1.9), 0)]
    _, _, seen, *_ = query(impl, robots, sensors, size=(20.0, 20.0))
    assert seen[0].tolist() == [2, 2]


@IMPLS
def test_robot_behind_block(impl):
    robots = [(5.0, 5.0, 0.0), (8.0, 5.0, 0.0)]
    blocks = [(7.0, 5.0, 0.0, 1, 0, 1)]
    sensors = [(0.0, 5.0, 0.5, ALL), (0.0, 5.0, 0.5, MASK_ROBOT)]
    dist, kind, seen, *_ = query(impl, robots, sensors, blocks)
    assert kind[0].tolist() == [KIND_BLOCK_A, KIND_ROBOT]
    assert dist[0, 0] == pytest.approx(1.5)
    assert dist[0, 1] == pytest.approx(3.0 - 2 * R_ROBOT)
    assert seen[0].tolist() == [1, 1]  # counts ignore occlusion


@IMPLS
def test_walls(impl):
    sensors = [(0.0, 5.0, 0.2, MASK_WALL), (3 * math.pi / 4, 5.0, 0.2, MASK_WALL),
               (0.0, 5.0, 0.2, MASK_FREE_BLOCK)]
    dist, kind, *_ = query(impl, [(1.0, 5.0, math.pi), (2.0, 5.0, 0.0)], sensors)
    assert kind[0].tolist() == [KIND_WALL, KIND_NONE, KIND_NONE]
    assert dist[0, 0] == pytest.approx(1.0 - R_ROBOT)
    # pointing up-left at 135°: the cone misses both walls' nearest points, the upper ray
    # (140.7°) meets x = 0 first
    assert kind[1, 1] == KIND_WALL
    assert dist[1, 1] == pytest.approx(2.0 / abs(math.cos(3 * math.pi / 4 + 0.1)) - R_ROBOT)
    assert dist[1, 0] == np.inf  # x = 10 is 8 m away, beyond range


@IMPLS
def test_walls_are_their_surfaces_wall_inset_inside_the_edges(impl):
    # pymunk walls are segments on the edges with a radius: they collide that far inside
    sensors = [(0.0, 5.0, 0.2, MASK_WALL), (math.pi / 2, 5.0, 0.2, MASK_WALL)]
    robots = [(1.0, 5.0, math.pi), (2.0, 9.0, 0.0)]
    for inset in (0.05, 0.4):
        dist, kind, *_ = query(impl, robots, sensors, wall_inset=inset)
        assert kind[0, 0] == kind[1, 1] == KIND_WALL
        assert dist[0, 0] == pytest.approx(1.0 - inset - R_ROBOT)  # x = 0 wall, behind robot 0
        assert dist[1, 1] == pytest.approx(1.0 - inset - R_ROBOT)  # y = 10 wall, left of robot 1
    # a robot centre beyond the surface (inside the wall's thickness) reads contact
    dist, *_ = query(impl, [(0.2, 5.0, math.pi)], sensors[:1], wall_inset=0.3)
    assert dist[0, 0] == 0.0


@IMPLS
def test_masks(impl):
    robots = [(5.0, 5.0, 0.0), (6.0, 5.2, 0.0)]
    blocks = [(6.0, 4.6, 0.0, 2, 0, 1),  # zone block A, 0.5 m
              (8.0, 5.0, 0.0, 1, 1, 3)]  # free block B, 2.5 m
    sensors = [(0.0, 5.0, 1.5, m) for m in (MASK_FREE_BLOCK, MASK_ZONE_BLOCK, MASK_ROBOT, 0)]
    dist, kind, seen, need, free = query(impl, robots, sensors, blocks)
    assert kind[0].tolist() == [KIND_BLOCK_B, KIND_BLOCK_A, KIND_ROBOT, KIND_NONE]
    assert dist[0, 0] == pytest.approx(2.5)
    assert dist[0, 1] == pytest.approx(math.hypot(0.75, 0.15) - R_ROBOT)
    assert dist[0, 3] == np.inf
    # counts are mask-independent; zone blocks never count
    assert seen[0].tolist() == [1] * 4
    assert need[0].tolist() == [3] * 4
    assert free[0].tolist() == [1] * 4


@IMPLS
def test_range_limit_is_inclusive(impl):
    blocks = [(7.0, 5.0, 0.0, 1, 0, 1)]  # d = 7 - .25 - 5 - .25 = 1.5 exactly
    sensors = [(0.0, 1.5, 0.3, ALL), (0.0, 1.4999, 0.3, ALL)]
    dist, kind, _, need, free = query(impl, [(5.0, 5.0, 0.0)], sensors, blocks)
    assert dist[0].tolist() == [1.5, np.inf]
    assert kind[0].tolist() == [KIND_BLOCK_A, KIND_NONE]
    assert free[0].tolist() == [1, 0] and need[0].tolist() == [1, 0]


@IMPLS
def test_full_circle(impl):
    blocks = [(3.0, 5.0, 0.0, 1, 0, 1)]  # straight behind
    sensors = [(0.0, 5.0, 2 * math.pi, NO_WALL), (0.0, 5.0, 3.0, NO_WALL),
               (math.pi, 5.0, 0.0, NO_WALL)]
    dist, kind, *_ = query(impl, [(5.0, 5.0, 0.0)], sensors, blocks)
    assert kind[0].tolist() == [KIND_BLOCK_A, KIND_NONE, KIND_BLOCK_A]
    assert dist[0, 0] == pytest.approx(1.5) and dist[0, 2] == pytest.approx(1.5)


@IMPLS
def test_overlap_gives_zero_in_every_cone(impl):
    blocks = [(5.1, 5.0, 0.7, 1, 2, 2)]
    sensors = [(b, 1.0, 0.1, MASK_FREE_BLOCK) for b in (0.0, math.pi / 2, math.pi, -2.0)]
    dist, kind, _, need, free = query(impl, [(5.0, 5.0, 0.0)], sensors, blocks)
    assert dist[0].tolist() == [0.0] * 4
    assert kind[0].tolist() == [KIND_BLOCK_C] * 4
    assert need[0].tolist() == [2] * 4 and free[0].tolist() == [1] * 4


@IMPLS
def test_inactive_robots(impl):
    robots = [(5.0, 5.0, 0.0), (6.0, 5.0, math.pi), (7.0, 5.0, math.pi)]
    sensors = [(0.0, 5.0, 1.0, ALL)]
    dist, kind, seen, *_ = query(impl, robots, sensors, active=[True, False, True])
    assert kind[0, 0] == KIND_ROBOT and dist[0, 0] == pytest.approx(2.0 - 2 * R_ROBOT)
    assert seen[0, 0] == 1 and seen[2, 0] == 1
    assert dist[1, 0] == np.inf and kind[1, 0] == KIND_NONE and seen[1, 0] == 0


@IMPLS
def test_counts(impl):
    robots = [(5.0, 5.0, 0.0), (6.0, 6.0, 0.0), (6.0, 4.0, 0.0), (4.0, 5.0, 0.0)]
    blocks = [(7.0, 5.0, 0.0, 1, 0, 1), (7.5, 6.0, 0.0, 1, 1, 2), (8.0, 4.0, 0.0, 1, 2, 3),
              (7.0, 4.5, 0.0, 2, 0, 5),  # zone block: never counted
              (9.8, 5.0, 0.0, 1, 0, 7),  # free but out of range
              (7.0, 5.0, 0.0, 0, 0, 9)]  # absent
    sensors = [(0.0, 4.0, 2.0, MASK_WALL), (0.0, 4.0, 2 * math.pi, MASK_WALL)]
    _, _, seen, need, free = query(impl, robots, sensors, blocks)
    assert seen[0].tolist() == [2, 3]
    assert need[0].tolist() == [6, 6]
    assert free[0].tolist() == [3, 3]


def random_scene(seed, n_worlds=3, n_robots=6, n_blocks=5):
    rng = np.random.default_rng(seed)
    side = 6.0
    robot_xy = rng.uniform(0.3, side - 0.3, (n_worlds, n_robots, 2))
    block_xy = rng.uniform(0.3, side - 0.3, (n_worlds, n_blocks, 2))
    # force the corner cases: a robot inside a block, two robots with overlapping centres
    robot_xy[:, 0] = block_xy[:, 0] + rng.uniform(-0.2, 0.2, (n_worlds, 2))
    robot_xy[:, 2] = robot_xy[:, 1] + rng.uniform(-0.2, 0.2, (n_worlds, 2))
    robot_xy[:, 3, 0] = 0.1  # centre within a radius of the wall
    fovs = np.array([0.2, 1.5, 3.0, 4.0, 2 * math.pi, math.pi])
    return (robot_xy, rng.uniform(-math.pi, math.pi, (n_worlds, n_robots)),
            rng.random((n_worlds, n_robots)) < 0.85, R_ROBOT,
            block_xy, rng.uniform(-math.pi, math.pi, (n_worlds, n_blocks)),
            rng.integers(0, 3, (n_worlds, n_blocks)).astype(np.int8),
            rng.integers(0, 3, (n_worlds, n_blocks)).astype(np.int8),
            rng.integers(1, 5, (n_worlds, n_blocks)).astype(np.int32), BLOCK, side, side,
            rng.uniform(-math.pi, math.pi, len(fovs)), rng.uniform(0.5, 4.0, len(fovs)),
            fovs, rng.integers(1, 16, len(fovs)).astype(np.int32))


@pytest.mark.parametrize("seed", range(8))
def test_kernel_matches_reference(seed):
    args = random_scene(seed)
    inset = 0.05 * (seed % 3)
    got = cone_query(*args, wall_inset=inset)
    want = cone_query_reference(*args, wall_inset=inset)
    np.testing.assert_allclose(got[0], want[0], rtol=0, atol=1e-9)
    for g, w in zip(got[1:], want[1:], strict=True):
        np.testing.assert_array_equal(g, w)
    assert got[1].dtype == np.int8 and got[2].dtype == np.int32 and got[0].dtype == np.float64
    assert np.isfinite(got[0]).mean() > 0.3  # the scene actually exercises the geometry


@pytest.mark.parametrize("seed", range(6))
def test_exact_geometry_against_sampling(seed):
    """Independent check of the closest-point-or-boundary-ray rule: sample the object densely,
    keep the points inside the cone, take the nearest."""
    rng = np.random.default_rng(100 + seed)
    fovs = np.array([0.2, 0.9, 1.5, 3.0, 3.5, 4.0, 5.5, 2 * math.pi])
    bearings = rng.uniform(-math.pi, math.pi, len(fovs))
    px, py, heading = 50.0, 50.0, rng.uniform(-math.pi, math.pi)
    cx, cy = px + rng.uniform(-2.0, 2.0), py + rng.uniform(-2.0, 2.0)
    block_angle = rng.uniform(-math.pi, math.pi)
    n = 401
    g = np.linspace(-0.5 * BLOCK, 0.5 * BLOCK, n)
    lx, ly = (a.ravel() for a in np.meshgrid(g, g))
    c, s = math.cos(block_angle), math.sin(block_angle)
    square = (cx + c * lx - s * ly, cy + s * lx + c * ly)
    rad, ang = (a.ravel() for a in np.meshgrid(np.linspace(0, R_ROBOT, n // 2),
                                               np.linspace(-math.pi, math.pi, 4 * n)))
    disc = (cx + rad * np.cos(ang), cy + rad * np.sin(ang))
    for pts, mask in ((square, MASK_FREE_BLOCK), (disc, MASK_ROBOT)):
        with_robot = mask == MASK_ROBOT
        robots = [(px, py, heading)] + [(cx, cy, 0.0)] * with_robot
        blocks = [] if with_robot else [(cx, cy, block_angle, 1, 0, 1)]
        sensors = np.stack([bearings, np.full_like(fovs, 10.0), fovs,
                            np.full_like(fovs, mask)], axis=1)
        dist, *_ = query(cone_query, robots, sensors, blocks, size=(100.0, 100.0))
        off = np.arctan2(pts[1] - py, pts[0] - px)
        r = np.maximum(np.hypot(pts[0] - px, pts[1] - py) - R_ROBOT, 0.0)
        for k, (bearing, fov) in enumerate(zip(bearings, fovs, strict=True)):
            rel = (off - heading - bearing + math.pi) % (2 * math.pi) - math.pi
            in_cone = np.abs(rel) <= 0.5 * fov
            sampled = r[in_cone].min() if in_cone.any() else np.inf
            if sampled == np.inf:
                assert dist[0, k] == np.inf
            else:
                assert dist[0, k] <= sampled + 1e-12  # exact min over a superset of samples
                assert dist[0, k] >= sampled - 2e-3  # grid spacing ~1.25e-3


def contacts(robots, blocks, eps=0.01):
    robots = np.asarray(robots, float).reshape(-1, 3)
    blocks = np.asarray(blocks, float).reshape(-1, 4)
    gap, side = touching(robots[None, :, :2], robots[None, :, 2], R_ROBOT, blocks[None, :, :2],
                         blocks[None, :, 2], blocks[None, :, 3].astype(np.int8), BLOCK, eps)
    return gap[0], side[0]


def test_touching_front_sides():
    robots = [(5.0, 5.0, 0.0),  # front (5.25, 5)
              (6.0, 5.0, math.pi),  # front (5.75, 5)
              (5.5, 5.5, -math.pi / 2),  # coming from above, front (5.5, 5.25)
              (5.5, 4.6, math.pi / 2)]  # from below, front 0.1 deep inside
    gap, side = contacts(robots, [(5.5, 5.0, 0.0, 1), (5.5, 5.0, math.pi / 2, 2)])
    assert side[:, 0].tolist() == [SIDE_LEFT, SIDE_RIGHT, SIDE_UP, SIDE_DOWN]
    # rotated a quarter turn, the block's local −x side faces down
    assert side[:, 1].tolist() == [SIDE_UP, SIDE_DOWN, SIDE_RIGHT, SIDE_LEFT]
    np.testing.assert_allclose(gap, 0.0, atol=1e-12)


def test_touching_gap_and_eps():
    robots = [(5.0, 5.0, 0.0), (5.0, 5.0, math.pi / 2)]
    blocks = [(5.505, 5.0, 0.0, 1),  # 5 mm ahead of robot 0: within eps
              (6.0, 5.0, 0.0, 1)]  # 0.5 m ahead
    gap, side = contacts(robots, blocks)
    assert gap[0, 0] == pytest.approx(0.005) and side[0, 0] == SIDE_LEFT
    assert gap[0, 1] == pytest.approx(0.5) and side[0, 1] == SIDE_NONE
    # robot 1 faces +y: the block touches its flank, not its front
    assert gap[1, 0] == pytest.approx(0.005) and side[1, 0] == SIDE_NONE
    gap, side = contacts(robots, blocks, eps=0.001)
    assert side[0, 0] == SIDE_NONE


def test_touching_absent_and_overlap():
    gap, side = contacts([(5.0, 5.0, 0.3)], [(5.0, 5.0, 0.0, 0), (5.1, 5.0, 0.4, 2)])
    assert gap[0, 0] == np.inf and side[0, 0] == SIDE_NONE
    assert gap[0, 1] == 0.0 and side[0, 1] != SIDE_NONE


def test_the_compiled_wrap_is_pythons_modulo_bit_for_bit():
    """``angles.wrap`` skips ``fmod`` within a turn of the range: the same bits as
    ``(a + π) % (2π) − π`` everywhere, at the range's ends, far off and for non-finite angles."""
    import numba

    from swarmenv.sensing.angles import wrap

    @numba.njit
    def wrap_all(a):
        out = np.empty_like(a)
        for i in range(a.size):
            out[i] = wrap(a[i])
        return out

    rng = np.random.default_rng(0)
    ends = [k * math.pi for k in (-3, -2, -1, 0, 1, 2, 3)]
    edge = [np.nextafter(e, d) for e in ends for d in (-np.inf, np.inf)]
    a = np.concatenate([rng.uniform(-10, 10, 20000), rng.uniform(-1e6, 1e6, 2000), ends, edge,
                        [-0.0, 1e-300, -1e-300, np.inf, -np.inf, np.nan]])
    got = wrap_all(a)
    want = np.array([(x + math.pi) % (2 * math.pi) - math.pi for x in a.tolist()])
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(np.signbit(got), np.signbit(want))
    finite = np.isfinite(a)
    assert (np.abs(got[finite]) <= math.pi).all()  # π itself where a + 2π rounds to a turn
