"""The support rule on its own (no physics): entities, centres of mass, floor and pipes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmenv.sim.ground import HOLE, PIPE, GroundMap, clip_to_disc
from swarmenv.sim.groups import line, pair, poses
from swarmenv.sim.sbot import SBotSpec
from swarmenv.sim.support import FootSpec, _on_whole_discs, entity_labels, support_depth, unsupported
from swarmenv.sim.terrain import build_terrain

T = build_terrain()
CFG = T.config
FOOT = FootSpec()
SPEC = SBotSpec()
GAP0, GAP1 = CFG.gap_x, CFG.gap_x + CFG.gap


def _group(grips, n, seed, heading=0.0):
    """Poses ``[1, n, 2]``, ``[1, n]`` and the grip array ``[1, n]`` of a group."""
    xy, _ = poses(grips, n, seed, heading)
    gripping = np.full(n, -1)
    for i, j, _slot in grips:
        gripping[i] = j
    return xy[None], gripping[None]


def _depth(xy, gripping, ground=T.ground):
    alive = np.ones(gripping.shape, dtype=bool)
    return support_depth(xy, entity_labels(gripping, alive), ground, FOOT)


def test_entity_labels_are_the_connected_components_of_the_grip_graph():
    rng = np.random.default_rng(3)
    for _ in range(20):
        b, r = 3, 12
        gripping = np.where(rng.random((b, r)) < 0.6, rng.integers(0, r, (b, r)), -1)
        gripping[gripping == np.arange(r)] = -1
        alive = rng.random((b, r)) < 0.9
        labels = entity_labels(gripping, alive)
        for w in range(b):  # a plain union-find over the live robots and their grips
            parent = list(range(r))

            def root(x, parent=parent):
                while parent[x] != x:
                    x = parent[x]
                return x

            for i in range(r):
                j = gripping[w, i]
                if j >= 0 and alive[w, i] and alive[w, j]:
                    parent[root(i)] = root(j)
            for i in range(r):
                for j in range(r):
                    if alive[w, i] and alive[w, j]:
                        assert (labels[w, i] == labels[w, j]) == (root(i) == root(j))
            assert (labels[w][~alive[w]] == -1).all()
            for i in np.flatnonzero(alive[w]):  # the label: the entity's smallest flat index
                mates = [j for j in range(r) if alive[w, j] and root(j) == root(i)]
                assert labels[w, i] == w * r + min(mates)
    assert len(np.unique(entity_labels(np.full((2, 3), -1), np.ones((2, 3), bool)))) == 6


def test_a_robot_stands_until_its_centre_is_within_the_margin_of_a_holes_edge():
    xs = np.array([3.5, 3.95, 3.99, 3.995 + 1e-4, 3.995 - 1e-4, 4.0, 4.03])
    xy = np.stack([xs, np.full_like(xs, 1.0)], -1)[:, None]
    depth = _depth(xy, np.full((len(xs), 1), -1))[:, 0]
    # the depth is the distance to the edge (away from it, the footprint's own rim)
    assert depth[0] == pytest.approx(FOOT.radius, rel=2e-3)
    np.testing.assert_allclose(depth[1:6], GAP0 - xs[1:6], atol=1e-9)
    assert depth[6] < 0
    down = unsupported(xy, np.full((len(xs), 1), -1), np.ones((len(xs), 1), bool), T.ground, FOOT)
    np.testing.assert_array_equal(down[:, 0], [False, False, False, True, False, True, True])


def _crossing_depths(n: int, heading: float = 0.0) -> np.ndarray:
    """Support depth of a line of n as its centre of mass moves across the gap in 1 mm steps."""
    xy, gripping = _group(line(n), n, (0.0, 0.0), heading)
    xy = xy - xy.mean(1, keepdims=True)
    coms = np.arange(GAP0 - 0.15, GAP1 + 0.15, 0.001)
    pts = xy + np.stack([coms, np.full_like(coms, 1.0)], -1)[:, None]
    return _depth(pts, np.repeat(gripping, len(coms), 0))[:, 0]


def test_a_line_of_four_bridges_the_gap_all_the_way_and_shorter_lines_fall_in():
    four = _crossing_depths(4)
    assert four.min() > 0.03  # the far end is down before the centre of mass leaves the near edge
    assert _crossing_depths(4, math.radians(25)).min() >= FOOT.margin
    for n in (1, 2, 3):
        depth = _crossing_depths(n)
        assert (depth < FOOT.margin).any(), n
        # the first moment without support comes as the centre of mass leaves the near edge
        first = np.argmax(depth < FOOT.margin)
        assert GAP0 - FOOT.margin - 0.004 < GAP0 - 0.15 + 0.001 * first <= GAP0 - FOOT.margin + 0.001
    # a line of 3 is unsupported for a few centimetres only: it falls short by 3.1 cm
    three = _crossing_depths(3)
    assert 0.03 < 0.001 * (three < FOOT.margin).sum() < 0.1


def test_one_robot_on_one_pipe_tips_over_and_two_side_by_side_on_both_pipes_stand():
    half = CFG.pipe_spacing / 2
    xs = np.arange(CFG.bridge_x + 0.06, CFG.bridge_x + CFG.bridge_hole - 0.06, 0.01)
    for dy in (0.0, 0.01, -0.02):  # on its pipe's top line or a little off it
        xy = np.stack([xs, np.full_like(xs, 1.0 - half + dy)], -1)[:, None]
        assert (_depth(xy, np.full((len(xs), 1), -1)) < FOOT.margin).all()
    d = 2 * SPEC.radius + SPEC.grip_reach
    for side, y in (("left", 1.0 - d / 2), ("right", 1.0 + d / 2)):
        for off in (0.0, 0.02, -0.02):
            xy, gripping = _group(pair(side), 2, (CFG.bridge_x - 0.2, y + off))
            pts = xy + np.stack([xs - xs[0] + 0.2 + 0.06, np.zeros_like(xs)], -1)[:, None]
            depth = _depth(pts, np.repeat(gripping, len(xs), 0))
            assert (depth >= FOOT.margin).all(), (side, off, depth.min())
    # the same pair, not gripped, is two robots on one pipe each: both fall
    xy, _ = _group(pair("left"), 2, (2.25, 1.0 - d / 2))
    assert (_depth(xy, np.full((1, 2), -1)) < FOOT.margin).all()


def _brute_depth(xy: np.ndarray, ground: GroundMap) -> float:
    """Depth of the centre of mass of robots at ``xy[n, 2]`` (one entity) in the convex hull
    of dense samples of their support, by scipy's hull."""
    from scipy.spatial import ConvexHull

    r = FOOT.radius
    g = np.arange(-r, r + 1e-9, 0.0005)
    disc = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    disc = disc[np.linalg.norm(disc, axis=1) <= r]
    pts = []
    for c in xy:
        p = c + disc
        code = ground.ground_at(p)
        pts.append(p[(code != HOLE) & (ground.pipe_distance(p) > 0)])
        for (a, b) in ground.pipe_ends:  # the pipes' top lines, sampled
            t = np.linspace(0, 1, 2001)[:, None]
            q = a + t * (b - a)
            pts.append(q[np.linalg.norm(q - c, axis=1) <= r])
    pts = np.concatenate(pts)
    if len(pts) < 3:
        return -np.inf
    try:
        hull = ConvexHull(pts)
    except Exception:  # collinear: no area to stand on
        return -np.inf
    com = xy.mean(0)
    return float(-(hull.equations[:, :2] @ com + hull.equations[:, 2]).max())


def test_the_support_depth_matches_a_brute_force_hull_near_holes_corners_and_pipes():
    g = GroundMap(3.0, 2.0, [(HOLE, (1.0, 1.0, 2.0, 2.0)), (HOLE, (2.4, 0.0, 2.6, 2.0))],
                  [((1.0, 1.3), (2.0, 1.3), 0.08), ((1.0, 1.5), (2.0, 1.5), 0.08)])
    rng = np.random.default_rng(7)
    centres = [(0.98, 0.98), (1.01, 0.98), (1.03, 1.03), (1.2, 0.96), (1.05, 1.31), (0.97, 1.3)]
    centres += [tuple(rng.uniform([0.9, 0.9], [2.1, 1.6])) for _ in range(10)]
    centres += [tuple(rng.uniform([2.3, 0.2], [2.7, 1.8])) for _ in range(5)]
    for c in centres:
        xy = np.array([c])
        got = float(_depth(xy[None], np.full((1, 1), -1), g)[0, 0])
        want = _brute_depth(xy, g)
        assert got == pytest.approx(want, abs=1.5e-3) or (want < 0 and got < 0), (c, got, want)
    # groups: a pair across the two pipes, a line reaching over the band hole
    for grips, n, seed, heading in ((pair("left"), 2, (1.3, 1.335), 0.0),
                                    (pair("left"), 2, (1.02, 1.335), 0.3),
                                    (line(3), 3, (2.63, 1.0), 0.0), (line(3), 3, (2.7, 1.0), 0.2)):
        xy, gripping = _group(grips, n, seed, heading)
        got = float(_depth(xy, gripping, g)[0, 0])
        want = _brute_depth(xy[0], g)
        assert got == pytest.approx(want, abs=1.5e-3) or (want < 0 and got < 0), (seed, got, want)


def _support_points(ground: GroundMap, centre: np.ndarray, foot: FootSpec,
                    u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points ``[M, C, 2]`` whose convex hull is the support of footprints round
    ``centre[M, 2]`` that reach a hole, and which of them count ``[M, C]``: the rim over
    ground, the holes' sides inside the footprint on their floor side, the pipes' top lines
    inside it."""
    rim = centre[:, None] + foot.radius * u[None]                         # [M, D, 2]
    code = ground.ground_at(rim)
    parts, ok = [rim], [(code != HOLE) & (code != PIPE)]
    if len(ground.holes):
        a, b, normal = ground.hole_edges()
        ends, meets = clip_to_disc(a, b, centre, foot.radius)             # [M, 4H, 2, 2]
        code = ground.ground_at(ends + foot.nudge * normal[None, :, None])
        parts.append(ends.reshape(len(centre), -1, 2))
        ok.append((meets[..., None] & (code != HOLE) & (code != PIPE)).reshape(len(centre), -1))
    if len(ground.pipe_ends):
        ends, meets = clip_to_disc(ground.pipe_ends[:, 0], ground.pipe_ends[:, 1], centre,
                                   foot.radius)
        parts.append(ends.reshape(len(centre), -1, 2))
        ok.append(np.repeat(meets, 2, axis=1))
    return np.concatenate(parts, 1), np.concatenate(ok, 1)


def test_the_compiled_support_extremes_are_those_of_every_candidate_point():
    """Near holes, each footprint's extreme support point in every direction comes from a
    kernel that clips only the holes in reach; it is the first best of every candidate point
    (rim, holes' sides, pipes) that counts, as :func:`_support_points` lists them (in numpy)."""
    from swarmenv.sim import support_kernels
    from swarmenv.sim.ground import grid_arrays
    from swarmenv.sim.terrain import scalable_config

    ground = build_terrain(scalable_config(100)).ground
    rng = np.random.default_rng(8)
    holes = ground.holes[rng.integers(0, len(ground.holes), 400)]
    # centres round holes' sides and corners, on pipes, and some far from any hole
    centre = np.concatenate([rng.uniform(holes[:, :2] - 0.07, holes[:, 2:] + 0.07),
                             rng.uniform([0.0, 0.0], [ground.width, ground.height], (200, 2))])
    centre = centre[ground.near_hole(centre, FOOT.radius)]
    assert len(centre) > 200
    k = np.arange(FOOT.directions)
    u = np.stack([np.cos(2 * np.pi * k / FOOT.directions), np.sin(2 * np.pi * k / FOOT.directions)], -1)
    pts, ok = _support_points(ground, centre, FOOT, u)
    v = np.where(ok[..., None], np.einsum("mcj,dj->mcd", pts, u), -np.inf)
    best = v.argmax(1)
    want_val = np.take_along_axis(v, best[:, None], 1)[:, 0]
    want_ext = np.take_along_axis(pts, best[..., None], 1)
    for nearest in (True, False):  # the two nearest rim samples a direction, or every one
        val, ext = np.empty_like(want_val), np.empty_like(want_ext)
        grid = ground.near_grid(FOOT.radius)
        support_kernels._near_extremes(centre, u, FOOT.radius, FOOT.radius ** 2, FOOT.nudge, ground.holes,
                               *grid.args(), ground.grid_args(), *ground.pipes()[:2],
                               *grid_arrays(ground.pipe_grid(FOOT.radius)), nearest, val, ext)
        np.testing.assert_array_equal(val, want_val)
        np.testing.assert_array_equal(ext, want_ext)
    # rounding at these coordinates is far below the heights' step between rim samples: the
    # kernel's nearest-only rule holds here
    assert FOOT.radius * (1 - math.cos(2 * math.pi / FOOT.directions)) > 1e-9 * (1 + np.abs(centre).max())
    assert (best >= FOOT.directions).any(1).mean() > 0.2  # sides and pipes: extremes of many
    assert (~ok[:, :FOOT.directions]).any(1).mean() > 0.5  # rim points over holes do not count


def test_unsupported_skips_entities_clear_of_holes_and_agrees_with_every_hull():
    # the shortcut (an entity none of whose footprints reaches a hole stands, if compact) gives
    # the falls that tracing every entity's hull gives, over scenes crowded round the holes and pipes
    t = build_terrain()
    rng = np.random.default_rng(5)
    b, r = 3, 80
    pos = np.stack([rng.uniform([1.5, 0.1], [4.6, 1.9], (b, r, 2))[..., 0],
                    rng.uniform(0.1, 1.9, (b, r))], -1)
    gripping = np.full((b, r), -1)
    for w in range(b):
        for i in rng.choice(r, 25, replace=False):
            gripping[w, i] = (i + 1) % r  # chains of gripped robots, some across holes
    # ... and compact lines of three, 0.13 m apart, some clear of the holes (the shortcut
    # takes them whole), some across
    start = rng.choice(r, 12, replace=False) // 3 * 3
    heading = rng.uniform(-np.pi, np.pi, (b, 12))
    for w in range(b):
        for j, i in enumerate(np.unique(start[start + 2 < r])):
            step = 0.13 * np.array([np.cos(heading[w, j]), np.sin(heading[w, j])])
            pos[w, i + 1], pos[w, i + 2] = pos[w, i] + step, pos[w, i] + 2 * step
            gripping[w, i], gripping[w, i + 1], gripping[w, i + 2] = -1, i, i + 1
    alive = rng.random((b, r)) < 0.9
    labels = entity_labels(gripping, alive).ravel()
    live = labels >= 0
    whole = np.zeros(labels.size, dtype=bool)
    whole[live] = _on_whole_discs(pos.reshape(-1, 2)[live], labels[live], labels.size, t.ground, FootSpec())
    size = np.bincount(labels[live], minlength=labels.size)[np.maximum(labels, 0)]
    assert (whole & (size >= 3)).sum() >= 9 and (~whole & live & (size >= 3)).sum() >= 9
    for foot in (FootSpec(), FootSpec(margin=0.06)):  # 0.06: no disc stands, no shortcut
        want = alive & ~(support_depth(pos, entity_labels(gripping, alive), t.ground, foot) >= foot.margin)
        got = unsupported(pos, gripping, alive, t.ground, foot)
        np.testing.assert_array_equal(got, want)
        assert 0 < got.sum() < alive.sum()


def _round_the_holes(seed: int, b: int, r: int, gripping_share: float):
    """The basic arena, a seeded rng, and ``b`` worlds of ``r`` live robots strewn over its
    holes and pipes, about ``gripping_share`` of them gripping the next robot."""
    rng = np.random.default_rng(seed)
    pos = np.stack([rng.uniform(1.5, 4.6, (b, r)), rng.uniform(0.1, 1.9, (b, r))], -1)
    gripping = np.where(rng.random((b, r)) < gripping_share, (np.arange(r) + 1) % r, -1)
    return build_terrain(), rng, pos, gripping, np.ones((b, r), dtype=bool)


def test_the_rim_cache_gives_the_depths_of_tracing_every_footprint_again():
    """Robots near the holes and pipes, half of them still from one step to the next, some
    gripping each other: with the cache, each step's depths and falls are those traced from
    scratch, and only the robots that moved (or first came near a hole) are traced again."""
    from swarmenv.sim.support import RimCache

    b, r = 2, 60
    t, rng, pos, gripping, alive = _round_the_holes(8, b, r, 0.3)
    cache = RimCache(b * r, FOOT.directions)
    traced = []
    for _ in range(8):
        labels = entity_labels(gripping, alive)
        got = support_depth(pos, labels, t.ground, FOOT, cache)
        np.testing.assert_array_equal(got, support_depth(pos, labels, t.ground, FOOT))
        np.testing.assert_array_equal(unsupported(pos, gripping, alive, t.ground, FOOT, cache),
                                      unsupported(pos, gripping, alive, t.ground, FOOT))
        traced.append(cache.traced)
        moving = rng.random((b, r)) < 0.5
        pos = pos + moving[..., None] * rng.normal(0.0, 0.01, (b, r, 2))
        alive &= rng.random((b, r)) < 0.97
    again = np.diff(traced)
    assert traced[0] > 10  # the robots near holes, traced once
    assert (again > 0).all() and (again < 0.8 * traced[0]).all()  # the moved ones only
    with pytest.raises(ValueError, match="beyond this cache"):
        support_depth(pos, entity_labels(gripping, alive), t.ground, FOOT, RimCache(3, FOOT.directions))


def test_entities_as_they_stood_are_not_checked_again_and_the_falls_are_the_same():
    """As in :class:`Falls`, step after step: robots near the holes and pipes move or stand,
    grips open and close (entities split and merge), the fallen leave play. Skipping the
    entities that are as they stood at the last check gives the falls of checking them all."""
    from swarmenv.sim.support import StoodStill

    b, r = 2, 90
    t, rng, pos, gripping, alive = _round_the_holes(9, b, r, 0.4)
    still, skipped, fell = StoodStill(), 0, 0
    for _ in range(30):
        labels = entity_labels(gripping, alive).ravel()
        want = unsupported(pos, gripping, alive, t.ground, FOOT)
        before = None if still.labels is None else (still.labels.copy(), still.bits.copy())
        got = unsupported(pos, gripping, alive, t.ground, FOOT, still=still)
        np.testing.assert_array_equal(got, want)
        if before is not None:
            same = (labels == before[0]) & (pos.reshape(-1, 2).view(np.int64) == before[1]).all(1)
            skipped += int(same.sum())
        fell += int(got.sum())
        alive &= ~got
        moving = rng.random((b, r)) < 0.15
        pos = pos + moving[..., None] * rng.normal(0.0, 0.03, (b, r, 2))
        flip = rng.random((b, r)) < 0.05  # a grip opens, or closes on the next robot
        gripping = np.where(flip, np.where(gripping >= 0, -1, (np.arange(r) + 1) % r), gripping)
    assert skipped > 0.3 * 30 * b * r and fell >= 10
