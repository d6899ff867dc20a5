"""Physics of construction: cooperation by friction, attachment, connection, zones, schema, fitness."""

from __future__ import annotations

import numpy as np
import pymunk
import pytest

import swarmenv
from swarmenv.controllers import make_baseline
from swarmenv.envs.construction.blocks import overlap_depth
from swarmenv.envs.construction.layout import Layout
from swarmenv.envs.construction.schema import LEVEL3_SCHEMA, SIDES, TYPES
from swarmenv.morphologies import Morphology, Sensor

R_ROBOT = 0.15
GAP = 0.005  # robot fronts start this close to a block side: within the touch distance


def make(n_robots: int, types: list[int], **config):
    counts = {f"n_{t.lower()}": types.count(i) for i, t in enumerate(TYPES)}
    return swarmenv.batched_env("construction-level2", n_worlds=1, morphology=3,
                                n_robots=n_robots, **counts, **config)


def layout(robots, blocks) -> Layout:
    """robots: [(x, y, heading)], blocks: [(x, y, angle, type)]."""
    r = np.array(robots, dtype=float).reshape(-1, 3)
    b = np.array(blocks, dtype=float).reshape(-1, 4)
    return Layout(r[:, :2], r[:, 2], b[:, :2], b[:, 2], b[:, 3].astype(np.int8))


def pushers_behind(x_block: float, y: float, n: int, size: float = 1.0):
    """n robots on the block's left side, facing +x, spread along the side."""
    ys = np.linspace(-0.3, 0.3, n) if n > 1 else [0.0]
    return [(x_block - size / 2 - R_ROBOT - GAP, y + dy, 0.0) for dy in ys]


def drive(env, steps: int, outputs=(1.0, 1.0)):
    act = np.broadcast_to(np.asarray(outputs, dtype=float), (1, env.n_robots, 2))
    for _ in range(steps):
        env.step(act)


@pytest.mark.parametrize(("block_type", "need"), [(0, 1), (1, 2), (2, 3)])
def test_k_minus_one_robots_cannot_move_a_block_and_k_can(block_type: int, need: int):
    for n, moves in ((need - 1, False), (need, True)):
        if n == 0:
            continue
        env = make(n, [block_type])
        env.reset(layouts=[layout(pushers_behind(10.0, 10.0, n), [(10.0, 10.0, 0.0, block_type)])])
        drive(env, 10)  # robots arrive and attach; their momentum may shove the block a little
        start = env.core.block_xy[0, 0].copy()
        assert moves or np.hypot(*(start - [10.0, 10.0])) < 0.05
        drive(env, 100)
        shift = np.hypot(*(env.core.block_xy[0, 0] - start))
        assert env.core.block_attached[0, 0] == n
        if moves:
            assert shift > 1.0, f"{n} robots should move a block needing {need}"
        else:
            assert shift < 1e-3, f"{n} robots pushed a block needing {need} by {shift:.4f} m"


def test_pushing_without_attachment_also_needs_the_quota():
    for n, moves in ((1, False), (2, True)):
        env = make(n, [1], attach=False)
        env.reset(layouts=[layout(pushers_behind(10.0, 10.0, n), [(10.0, 10.0, 0.0, 1)])])
        drive(env, 100)
        shift = np.hypot(*(env.core.block_xy[0, 0] - [10.0, 10.0]))
        assert (shift > 0.5) == moves
        assert env.core.robot_block.max() == -1  # nobody attached


def test_two_free_blocks_connect_snap_flush_and_never_move_again():
    env = make(4, [0, 0])
    robots = pushers_behind(8.0, 10.0, 1) + [(11.2 + R_ROBOT + GAP, 10.0 + dy, np.pi)
                                             for dy in (-0.3, 0.0, 0.3)]
    env.reset(layouts=[layout(robots, [(8.0, 10.0, 0.1, 0), (9.3, 10.0, 0.0, 0)])])
    drive(env, 3)
    core = env.core
    assert core.block_state[0].tolist() == [2, 2]
    assert core.n_zones()[0] == 1
    # flush against the side and turned to the quarter turn of the block it joined
    assert np.hypot(*(core.block_xy[0, 0] - core.block_xy[0, 1])) == pytest.approx(1.0)
    assert np.cos(4 * (core.block_angle[0, 0] - core.block_angle[0, 1])) == pytest.approx(1.0)
    assert core.robot_block[0, 0] == -1  # let go on connection
    before = core.block_xy[0].copy(), core.block_angle[0].copy()
    drive(env, 150)  # three robots shove the zone from the other side
    np.testing.assert_array_equal(core.block_xy[0], before[0])
    np.testing.assert_array_equal(core.block_angle[0], before[1])
    assert core.infos()["n_A"][0] == 2


def test_a_fourth_zone_never_forms():
    pairs = [(4.0, 4.0), (4.0, 12.0), (12.0, 4.0), (12.0, 12.0)]
    robots, blocks = [], []
    for x, y in pairs:
        robots += pushers_behind(x, y, 1)
        blocks += [(x, y, 0.0, 0), (x + 1.2, y, 0.0, 0)]
    env = make(4, [0] * 8)
    env.reset(layouts=[layout(robots, blocks)])
    drive(env, 20)
    assert env.core.n_zones()[0] == 3
    assert (env.core.block_state[0] == 2).sum() == 6


def test_block_joining_two_zones_merges_them():
    # zone X: blocks 0, 1 in a row; zone Y: blocks 2, 3 in a column above the spot right
    # of block 1. Block 4, pushed left, lands on that spot, touching both zones.
    blocks = [(9.0, 10.0, 0.0, 0), (10.0, 10.0, 0.0, 0), (11.0, 11.0, 0.0, 0),
              (11.0, 12.0, 0.0, 0), (11.8, 10.0, 0.0, 0)]
    robots = [(11.8 + 0.5 + R_ROBOT + GAP, 10.0, np.pi)]
    env = make(1, [0] * 5)
    env.reset(layouts=[layout(robots, blocks)])
    core = env.core
    for pair in ((0, 1), (2, 3)):
        assert core._join(0, pair[0], pair[1])
    assert core.n_zones()[0] == 2
    drive(env, 10)
    assert core.block_state[0, 4] == 2
    np.testing.assert_allclose(core.block_xy[0, 4], [11.0, 10.0], atol=1e-9)
    assert core.n_zones()[0] == 1
    assert len(set(core.block_zone[0].tolist())) == 1


def _schema_case(t_type: int, t_side: int, j_type: int, j_side: int) -> bool:
    """Push a block of j_type, its side j_side first, against side t_side of a t_type block."""
    normals = {0: (-1, 0), 1: (1, 0), 2: (0, 1), 3: (0, -1)}
    n = np.array(normals[t_side], dtype=float)
    t_xy = np.array([10.0, 10.0])
    j_xy = t_xy + n * 1.15
    u = -n  # from J towards T
    angle = np.arctan2(u[1], u[0]) - np.arctan2(normals[j_side][1], normals[j_side][0])
    robot = j_xy - u * (0.5 + R_ROBOT + GAP)
    env = make(1, sorted([t_type, j_type]), cooperation=False, schema=LEVEL3_SCHEMA)
    blocks = [(*t_xy, 0.0, t_type), (*j_xy, angle, j_type)]
    env.reset(layouts=[layout([(*robot, np.arctan2(u[1], u[0]))], blocks)])
    drive(env, 10)
    return bool((env.core.block_state[0] == 2).all())


@pytest.mark.parametrize("t_type", range(3))
@pytest.mark.parametrize("t_side", range(4))
def test_level3_schema_cell(t_type: int, t_side: int):
    accepted = LEVEL3_SCHEMA[TYPES[t_type]][SIDES[t_side]]
    for j_type in range(3):
        # the joiner shows a side that accepts the target, so only this cell decides
        j_side = next(s for s in range(4) if TYPES[t_type] in LEVEL3_SCHEMA[TYPES[j_type]][SIDES[s]])
        got = _schema_case(t_type, t_side, j_type, j_side)
        assert got == (TYPES[j_type] in accepted), (
            f"{TYPES[j_type]} onto {TYPES[t_type]}.{SIDES[t_side]}: connected={got}")


def test_level3_schema_checks_the_joiners_side_too():
    # A.left accepts B, but B.up accepts only B and C: a B showing its up side is refused
    assert not _schema_case(0, 0, 1, 2)
    assert _schema_case(0, 0, 1, 0)  # B.left accepts A


def test_fitness_and_rewards_match_hand_computed_case():
    # types A, A, B, C; A pushed into C: F = (0.3 + 1.0) / (0.3·2 + 0.6 + 1.0)
    env = make(1, [0, 0, 1, 2])
    blocks = [(8.0, 10.0, 0.0, 0), (4.0, 4.0, 0.0, 0), (4.0, 16.0, 0.0, 1), (9.3, 10.0, 0.0, 2)]
    env.reset(layouts=[layout(pushers_behind(8.0, 10.0, 1), blocks)])
    total = 0.0
    for _ in range(5):
        _, reward, *_ , info = env.step(np.ones((1, 1, 2)))
        total += reward[0, 0]
    expected = (0.3 + 1.0) / (0.3 * 2 + 0.6 + 1.0)
    assert env.fitness()[0] == pytest.approx(expected)
    assert total == pytest.approx(expected)
    assert (info["n_A"][0], info["n_B"][0], info["n_C"][0]) == (1, 0, 1)


WATSON_SIZE, WATSON_R = 2.0, 0.5  # the watson preset's block side and robot radius


def watson(robots, blocks):
    """A watson world with hand-placed robots and blocks (one A, one B)."""
    env = swarmenv.batched_env("construction-watson", n_worlds=1, morphology="sectors-3-r20",
                               n_robots=len(robots), n_a=1, n_b=1)
    env.reset(layouts=[layout(robots, blocks)])
    return env


def test_watson_fitness_counts_finds_but_no_connection_of_far_apart_blocks():
    # robot 0 attaches to the A block, robots 1 and 2 to the B block, far away
    x_a, x_b = 20.0 - WATSON_SIZE / 2 - WATSON_R - GAP, 60.0 - WATSON_SIZE / 2 - WATSON_R - GAP
    env = watson([(x_a, 20.0, 0.0), (x_b, 59.45, 0.0), (x_b, 60.55, 0.0)],
                 [(20.0, 20.0, 0.0, 0), (60.0, 60.0, 0.0, 1)])
    for _ in range(5):
        env.step(np.full((1, 3, 2), 0.5))  # stand still, attached: both blocks have their quota
    assert env.core.block_attached[0].tolist() == [1, 2]
    assert (env.core.block_state[0] == 1).all()
    # a = min(1, 1) + min(2, 2) = 3 finds; b = 0: nothing connected. f = 3 / (2 + 3)
    assert env.fitness()[0] == pytest.approx(3 / 5)


@pytest.mark.parametrize(("b_robots", "expected"), [(2, (3 + 2) / 5), (0, (1 + 1) / 5)])
def test_watson_b_counts_blocks_connected_while_pushed_by_their_quota(b_robots, expected):
    # A at (20, 20) with one robot; B 0.3 m to its right, with two robots or none. They
    # connect at once; B counts in b only if its own two robots pushed it then.
    x_b = 20.0 + WATSON_SIZE + 0.3
    robots = [(20.0 - WATSON_SIZE / 2 - WATSON_R - GAP, 20.0, 0.0)]
    robots += [(x_b + WATSON_SIZE / 2 + WATSON_R + GAP, y, np.pi) for y in (19.45, 20.55)][:b_robots]
    env = watson(robots, [(20.0, 20.0, 0.0, 0), (x_b, 20.0, 0.0, 1)])
    for _ in range(3):
        env.step(np.full((1, len(robots), 2), 0.5))
    assert (env.core.block_state[0] == 2).all()
    assert env.fitness()[0] == pytest.approx(expected)


def test_attached_robot_lets_go_after_the_timeout_and_backs_off():
    env = make(1, [1], attach_timeout=2.0, backoff=1.0)
    env.reset(layouts=[layout(pushers_behind(10.0, 10.0, 1), [(10.0, 10.0, 0.0, 1)])])
    drive(env, 5)
    assert env.core.robot_block[0, 0] == 0
    drive(env, 20)  # 2.5 s in total, alone on a B block
    assert env.core.robot_block[0, 0] == -1
    x0 = env.core.robot_xy[0, 0, 0]
    drive(env, 5)
    assert env.core.robot_xy[0, 0, 0] < x0 - 0.05  # reversing, although told to go forward


def _stand(env, steps: int):
    drive(env, steps, outputs=(0.5, 0.5))


@pytest.mark.parametrize(("gap", "connects"), [(0.30, True), (0.40, False)])
def test_connection_threshold_is_0_35_m_edge_to_edge(gap: float, connects: bool):
    # an attached robot standing still keeps the A block's quota and the gap unchanged
    x_j = 10.0 + 1.0 + gap
    env = make(1, [0, 0])
    env.reset(layouts=[layout([(x_j + 0.5 + R_ROBOT + GAP, 10.0, np.pi)],
                              [(10.0, 10.0, 0.0, 0), (x_j, 10.0, 0.0, 0)])])
    _stand(env, 20)
    core = env.core
    assert (core.block_state[0] == 2).all() == connects
    if not connects:
        assert core.block_attached[0, 1] == 1  # pushed by its quota: only the distance stops it
        assert core.block_xy[0, 1, 0] == pytest.approx(x_j, abs=1e-6)


@pytest.mark.parametrize("attach", [True, False])
def test_a_block_pushed_by_fewer_robots_than_it_needs_never_connects(attach: bool):
    # a C block 0.1 m right of a zone of two A blocks, and of nothing else; robots behind it
    # drive it towards the zone: two of them never connect it, three do
    for n, connects in ((2, False), (3, True)):
        env = make(n, [0, 0, 2], attach=attach)
        robots = [(12.1 + R_ROBOT + GAP, 10.0 + dy, np.pi) for dy in np.linspace(-0.35, 0.35, n)]
        env.reset(layouts=[layout(robots, [(9.0, 10.0, 0.0, 0), (10.0, 10.0, 0.0, 0),
                                           (11.6, 10.0, 0.0, 2)])])
        core = env.core
        assert core._join(0, 0, 1)
        pushed = 0
        for _ in range(30):
            drive(env, 1)
            pushed = max(pushed, core.pushers[0, 2])
        assert (core.block_state[0, 2] == 2) == connects, f"{n} robots on a C block"
        assert pushed == n  # every robot pushed it


def test_a_block_is_never_frozen_onto_a_place_a_zone_block_holds():
    # level 3: zone A (10, 10) + B (11, 10). A pushed A arrives at (11.1, 11.05): the schema
    # refuses it on B's up side (B.up takes B, C); the fallback, the A zone block's right
    # side, is B's own place. The block must stay free, not be frozen onto B.
    env = make(1, [0, 0, 1], schema=LEVEL3_SCHEMA)
    env.reset(layouts=[layout([(11.1, 11.05 + 0.5 + R_ROBOT + GAP, -np.pi / 2)],
                              [(10.0, 10.0, 0.0, 0), (11.1, 11.05, 0.0, 0), (11.0, 10.0, 0.0, 1)])])
    core = env.core
    assert core._join(0, 2, 0)  # the zone: B on the A block's right side
    _stand(env, 5)
    assert core.block_attached[0, 1] == 1  # pushed by its quota, in reach of both zone blocks
    assert core.block_state[0].tolist() == [2, 1, 2]
    np.testing.assert_allclose(core.block_xy[0, 1], [11.1, 11.05], atol=1e-6)
    assert (env.counts()[0] == [1, 1, 0]).all()
    depth = overlap_depth(core.block_xy[0, 1], core.block_angle[0, 1], core.block_xy[0, 2],
                          core.block_angle[0, 2], 1.0)
    assert depth < 0.1


def _pair_overlaps(core) -> tuple[np.ndarray, np.ndarray]:
    """Overlap depth of every pair of present blocks [B, P] and whether both are in zones."""
    i, j = np.triu_indices(core.n_blocks, 1)
    xy, angle = core.block_xy, core.block_angle
    depth = overlap_depth(xy[:, i], angle[:, i], xy[:, j], angle[:, j], core.config.block_size)
    present = (core.block_state[:, i] > 0) & (core.block_state[:, j] > 0)
    zone = (core.block_state[:, i] == 2) & (core.block_state[:, j] == 2)
    return np.where(present, depth, -np.inf), zone


def test_blocks_never_overlap_in_long_seeded_runs():
    # level 3 (its schema refuses joins, so joins fall back to other blocks), reactive robots
    env = swarmenv.batched_env("construction-level3", n_worlds=4, morphology=1)
    obs = env.reset(seed=[104, 105, 106, 107])
    ctrl = make_baseline("reactive", 1)
    core = env.core
    # pymunk lets resting contacts sink in by up to its collision slop; zone blocks are placed
    # flush by the task, so they may not overlap at all
    slop = core.io.worlds[0].space.collision_slop
    zone_blocks = 0
    for step in range(1000):
        obs, *_ = env.step(ctrl.act(obs))
        depth, zone = _pair_overlaps(core)
        assert depth.max() <= slop + 1e-6, f"step {step}: blocks overlap by {depth.max():.3f} m"
        assert depth[zone].max(initial=-np.inf) <= 1e-6, f"step {step}: zone blocks overlap"
        zone_blocks = max(zone_blocks, int((core.block_state == 2).sum()))
    assert zone_blocks >= 4  # the runs did build


def test_walls_are_sensed_at_the_surface_pymunk_collides_with():
    # proximity sensors facing each wall; the true gap is pymunk's distance to the wall shapes
    sensor = Morphology("front", (Sensor("proximity", 0),))
    robots = [(19.0, 10.0, 0.0), (10.0, 0.6, -np.pi / 2), (0.5, 4.0, np.pi), (4.0, 19.3, np.pi / 2)]
    env = swarmenv.batched_env("construction-level2", n_worlds=1, morphology=sensor,
                               n_robots=4, n_a=1, n_b=0, n_c=0)
    obs = env.reset(layouts=[layout(robots, [(10.0, 10.0, 0.0, 0)])])
    walls = [s for s in env.core.io.worlds[0].space.shapes if isinstance(s, pymunk.Segment)]
    assert len(walls) == 4

    def gaps() -> np.ndarray:
        return np.array([max(min(w.point_query(tuple(p)).distance for w in walls) - R_ROBOT, 0.0)
                         for p in env.core.robot_xy[0]])

    start = gaps()
    assert start.min() > 0.2  # the robots are clear of the walls
    np.testing.assert_allclose(obs[0, :, 0], 1.0 - start, atol=1e-6)
    for _ in range(40):  # drive into the walls until pymunk stops them
        obs, *_ = env.step(np.ones((1, 4, 2)))
    assert gaps().max() < 1e-6
    np.testing.assert_allclose(obs[0, :, 0], 1.0, atol=1e-6)
