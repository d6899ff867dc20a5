"""Sensor values per type (docs/construction.md, Sensors), read through SensorBank on built scenes.

Every scene is one 20 m × 20 m world with robot 0 at its centre, so walls are ~10 m away (beyond
every default range) unless a test moves the robot next to one. Walls are pymunk segments of radius
WALL on the arena's edges, so their surfaces are WALL inside them. Objects are placed so that `d`,
the distance from robot 0's edge to the object's nearest point, is known exactly.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmenv.morphologies import Morphology, Sensor, get
from swarmenv.sensing.sensors import Scene, SensorBank, SensorParams

RADIUS = 0.15
BLOCK = 1.0
HS = 0.5 * BLOCK
ARENA = 20.0
WALL = 0.05
CX, CY = 10.0, 10.0
FREE, ZONE = 1, 2
A, B, C = 0, 1, 2
TAU = 2 * math.pi
TYPES = ("proximity", "ultrasonic", "colour_proximity", "colour_ranged", "camera", "construction",
         "sector")


# ---------------------------------------------------------------- scene building


def make_scene(robots, blocks=(), active=None, arena=ARENA, wall=WALL):
    """One world. robots: (x, y, heading); blocks: (x, y, angle, state, type), need = type + 1."""
    r = np.asarray(robots, float).reshape(-1, 3)
    b = np.asarray(blocks, float).reshape(-1, 5)
    act = np.ones(len(r), bool) if active is None else np.asarray(active, bool)
    btype = b[:, 4].astype(np.int8)
    return Scene(robot_xy=r[None, :, :2], robot_angle=r[None, :, 2], robot_active=act[None],
                 robot_radius=RADIUS, block_xy=b[None, :, :2], block_angle=b[None, :, 2],
                 block_state=b[None, :, 3].astype(np.int8), block_type=btype[None],
                 block_need=(btype.astype(np.int32) + 1)[None], block_size=BLOCK,
                 width=arena, height=arena, wall_inset=wall)


def morph(*sensors):
    return sensors[0] if isinstance(sensors[0], Morphology) else Morphology("test", sensors)


def read(sensors, robots, blocks=(), params=None, **kw):
    """Robot 0's observation (with the default SensorParams unless given)."""
    sensors = sensors if isinstance(sensors, (list, tuple)) else [sensors]
    return SensorBank(morph(*sensors), params or SensorParams()).read(make_scene(robots, blocks, **kw))[0, 0]


def me(heading=0.0):
    return (CX, CY, heading)


def at(direction, dist, origin=(CX, CY)):
    return origin[0] + dist * math.cos(direction), origin[1] + dist * math.sin(direction)


def block(direction, d, state=FREE, btype=A, corner=False, origin=(CX, CY)):
    """A block in world `direction` whose nearest point is at edge distance `d` from robot 0.

    Face-on (a side perpendicular to the line of sight) or, with `corner`, turned 45° so that a
    corner points at the robot."""
    if corner:
        x, y = at(direction, RADIUS + d + HS * math.sqrt(2.0), origin)
        return (x, y, direction + math.pi / 4, state, btype)
    x, y = at(direction, RADIUS + d + HS, origin)
    return (x, y, direction, state, btype)


def robot(direction, d, heading=0.0, origin=(CX, CY)):
    """Another robot in world `direction` at edge-to-edge distance `d` from robot 0."""
    return (*at(direction, 2 * RADIUS + d, origin), heading)


def facing_wall(d, heading=0.0):
    """Robot 0 pose with the wall's surface (x = ARENA − WALL) straight ahead at edge distance `d`."""
    assert heading == 0.0
    return (ARENA - WALL - RADIUS - d, CY, 0.0)


def ultrasonic_value(d):
    return 1.0 if d <= 0.2 else 1.0 - (d - 0.2) / 3.8


HEADINGS = pytest.mark.parametrize("heading", [0.0, 1.1, -2.6])


# ---------------------------------------------------------------- proximity


@HEADINGS
@pytest.mark.parametrize("bearing", [0, 40, -140, 180])
@pytest.mark.parametrize("d", [0.0, 0.3, 0.75, 0.98])
@pytest.mark.parametrize("corner", [False, True], ids=["face", "corner"])
def test_proximity_block(heading, bearing, d, corner):
    obs = read(Sensor("proximity", bearing), [me(heading)],
               [block(heading + math.radians(bearing), d, corner=corner)])
    assert obs[0] == pytest.approx(1.0 - d / 1.0, abs=1e-6)


@pytest.mark.parametrize("d", [0.0, 0.4, 0.9])
def test_proximity_sees_robots(d):
    obs = read(Sensor("proximity", 90), [me(0.3), robot(0.3 + math.pi / 2, d)])
    assert obs[0] == pytest.approx(1.0 - d, abs=1e-6)


@pytest.mark.parametrize("d", [0.0, 0.4, 0.9])
def test_proximity_sees_walls(d):
    assert read(Sensor("proximity", 0), [facing_wall(d)])[0] == pytest.approx(1.0 - d, abs=1e-6)


@pytest.mark.parametrize("wall", [0.0, 0.05, 0.3])
def test_walls_are_sensed_at_their_surface_inside_the_edge(wall):
    # robot 0 faces the x = ARENA edge, 0.5 m from it: the surface is `wall` nearer
    pose = (ARENA - RADIUS - 0.5, CY, 0.0)
    obs = read(Sensor("proximity", 0), [pose], wall=wall)
    assert obs[0] == pytest.approx(1.0 - (0.5 - wall), abs=1e-6)


def test_proximity_reads_the_closest_object():
    sensor = Sensor("proximity", 0)
    near_robot = read(sensor, [me(), robot(0.0, 0.3)], [block(0.0, 0.7)])
    assert near_robot[0] == pytest.approx(0.7, abs=1e-6)
    near_block = read(sensor, [me(), robot(0.0, 0.7)], [block(0.0, 0.3)])
    assert near_block[0] == pytest.approx(0.7, abs=1e-6)


def test_proximity_out_of_range_reads_zero():
    sensor = Sensor("proximity", 0)
    assert read(sensor, [me()], [block(0.0, 1.05)])[0] == 0.0
    assert read(sensor, [me(), robot(0.0, 1.05)])[0] == 0.0
    assert read(sensor, [facing_wall(1.05)])[0] == 0.0


def test_bearings_are_counter_clockwise_from_the_heading():
    m4 = get(4)
    left, right = m4.index("proximity@90"), m4.index("proximity@-90")
    # heading +y: its left (+90°) is -x
    obs = read(m4, [me(math.pi / 2)], [block(math.pi, 0.4)])
    assert obs[left] == pytest.approx(0.6, abs=1e-6)
    assert obs[right] == 0.0


# ---------------------------------------------------------------- ultrasonic


@pytest.mark.parametrize("d", [0.0, 0.1, 0.2, 0.21, 1.0, 2.5, 3.9])
@pytest.mark.parametrize("target", ["block", "robot", "wall"])
def test_ultrasonic(d, target):
    sensor = Sensor("ultrasonic", 0)
    if target == "block":
        obs = read(sensor, [me(-0.7)], [block(-0.7, d, btype=C)])
    elif target == "robot":
        obs = read(sensor, [me(-0.7), robot(-0.7, d)])
    else:
        obs = read(sensor, [facing_wall(d)])
    assert obs[0] == pytest.approx(ultrasonic_value(d), abs=1e-6)


def test_ultrasonic_out_of_range_reads_zero():
    sensor = Sensor("ultrasonic", 90)
    assert read(sensor, [me(), robot(math.pi / 2, 4.05)], [block(math.pi / 2, 4.1)])[0] == 0.0


def test_sensor_params_default_to_the_documented_dead_zone_and_code_step():
    assert SensorParams() == SensorParams(ultrasonic_dead_zone=0.2, colour_step=0.2)


@pytest.mark.parametrize(("dead", "d", "value"), [(0.5, 0.3, 1.0), (0.5, 0.5, 1.0),
                                                  (0.5, 1.0, 1.0 - 0.5 / 3.5), (0.0, 1.0, 0.75)])
def test_ultrasonic_dead_zone_is_a_parameter(dead, d, value):
    obs = read(Sensor("ultrasonic", 0), [me()], [block(0.0, d)],
               params=SensorParams(ultrasonic_dead_zone=dead))
    assert obs[0] == pytest.approx(value, abs=1e-6)


def test_colour_step_is_a_parameter():
    params = SensorParams(colour_step=0.1)
    sensor = Sensor("colour_ranged", 0)
    assert read(sensor, [me()], [block(0.0, 1.0, btype=C)], params=params)[0] == pytest.approx(0.3)
    assert read(sensor, [me(), robot(0.0, 1.0)], params=params)[0] == pytest.approx(0.4)
    assert read(sensor, [facing_wall(1.0)], params=params)[0] == pytest.approx(0.5)


def test_bad_sensor_params_are_errors():
    with pytest.raises(ValueError, match="ultrasonic_dead_zone"):
        SensorParams(ultrasonic_dead_zone=-0.1)
    with pytest.raises(ValueError, match="colour_step"):
        SensorParams(colour_step=0.25)  # the wall's code would read 1.25
    with pytest.raises(ValueError, match="must exceed its dead zone"):
        SensorBank(Morphology("short", (Sensor("ultrasonic", 0, range=0.2),)))


# ---------------------------------------------------------------- colour proximity


@HEADINGS
@pytest.mark.parametrize("d", [0.0, 1.5, 2.9])
@pytest.mark.parametrize("btype", [A, B, C])
def test_colour_proximity_free_block(heading, d, btype):
    obs = read(Sensor("colour_proximity", 0), [me(heading)], [block(heading, d, btype=btype)])
    assert obs[0] == pytest.approx(1.0 - d / 3.0, abs=1e-6)


def test_colour_proximity_ignores_closer_robot_and_zone_block():
    obs = read(Sensor("colour_proximity", 0), [me(), robot(0.6, 0.3)],
               [block(0.0, 1.5), block(-1.0, 0.8, state=ZONE)])
    assert obs[0] == pytest.approx(0.5, abs=1e-6)


def test_colour_proximity_sees_no_robot_zone_block_or_wall():
    sensor = Sensor("colour_proximity", 0)
    assert read(sensor, [me(), robot(0.0, 0.3)], [block(0.7, 0.5, state=ZONE)])[0] == 0.0
    assert read(sensor, [facing_wall(0.2)])[0] == 0.0


def test_colour_proximity_out_of_range_reads_zero():
    assert read(Sensor("colour_proximity", 0), [me()], [block(0.0, 3.1)])[0] == 0.0


# ---------------------------------------------------------------- colour ranged


@pytest.mark.parametrize(("target", "code"),
                         [("A", 0.2), ("B", 0.4), ("C", 0.6), ("robot", 0.8), ("wall", 1.0)])
def test_colour_ranged_codes(target, code):
    sensor = Sensor("colour_ranged", 15)
    direction = 0.4 + math.radians(15)
    if target == "robot":
        obs = read(sensor, [me(0.4), robot(direction, 1.0)])
    elif target == "wall":
        obs = read(Sensor("colour_ranged", 0), [facing_wall(1.0)])
    else:
        obs = read(sensor, [me(0.4)], [block(direction, 1.0, btype="ABC".index(target))])
    assert obs[0] == pytest.approx(code, abs=1e-6)


def test_colour_ranged_codes_the_closest_object():
    sensor = Sensor("colour_ranged", 0)
    # robot closer than a B block
    assert read(sensor, [me(), robot(0.4, 1.0)], [block(-0.3, 2.0, btype=B)])[0] == pytest.approx(0.8)
    # C block closer than a robot
    assert read(sensor, [me(), robot(0.4, 2.0)], [block(-0.3, 1.0, btype=C)])[0] == pytest.approx(0.6)
    # of two blocks the closer one, whichever comes first in the arrays
    for blocks in ([block(0.4, 1.2, btype=A), block(-0.4, 0.6, btype=B)],
                   [block(-0.4, 0.6, btype=B), block(0.4, 1.2, btype=A)]):
        assert read(sensor, [me()], blocks)[0] == pytest.approx(0.4)
    # a robot closer than the wall ahead
    assert read(sensor, [facing_wall(1.0), robot(0.7, 0.2, origin=facing_wall(1.0)[:2])])[0] == (
        pytest.approx(0.8))


def test_colour_ranged_out_of_range_reads_zero():
    sensor = Sensor("colour_ranged", 0)
    assert read(sensor, [me(), robot(0.2, 3.01)], [block(0.0, 3.01, btype=C)])[0] == 0.0
    assert read(sensor, [me(), robot(0.2, 2.99)])[0] == pytest.approx(0.8)



@pytest.mark.parametrize(("edge_distance", "code"), [(2.99, 0.6), (3.01, 0.0)])
def test_colour_ranged_range_applies_to_the_part_inside_the_cone(edge_distance, code):
    # A C block above the cone's left edge: its nearest point (its lower-left corner, ~2.7 m) is
    # outside the cone; the left boundary ray enters its bottom face at `edge_distance`.
    half, t = 0.75, edge_distance + RADIUS
    bottom = t * math.sin(half)
    assert 1.9 < t * math.cos(half) < 2.9  # the ray meets the bottom face, x in [1.9, 2.9]
    corner = math.hypot(1.9, bottom)
    assert corner - RADIUS < 3.0 and math.atan2(bottom, 1.9) > half
    blocks = [(CX + 2.4, CY + bottom + HS, 0.0, FREE, C)]
    assert read(Sensor("colour_ranged", 0), [me()], blocks)[0] == pytest.approx(code)

# ---------------------------------------------------------------- low-res camera

CAMERA_ROBOTS = [robot(-0.5, 0.4), robot(-0.2, 1.0), robot(0.2, 0.6), robot(0.5, 1.4)]


@pytest.mark.parametrize(("btype", "n_robots", "expected"),
                         [(B, 1, 0.5), (C, 4, 1.0), (C, 3, 1.0), (C, 2, 2 / 3), (C, 1, 1 / 3),
                          (A, 1, 1.0), (A, 0, 0.0), (B, 2, 1.0)])
def test_camera_robots_over_need(btype, n_robots, expected):
    obs = read(Sensor("camera", 0), [me(), *CAMERA_ROBOTS[:n_robots]], [block(0.0, 2.0, btype=btype)])
    assert obs[0] == pytest.approx(expected, abs=1e-6)


@HEADINGS
def test_camera_at_a_bearing_with_two_blocks(heading):
    rot = heading + math.radians(-15)
    robots = [me(heading), *(robot(rot + dd, d) for dd, d in ((-0.3, 0.5), (0.3, 0.9)))]
    blocks = [block(rot + 0.35, 1.5, btype=B), block(rot - 0.35, 2.2, btype=C)]
    obs = read(Sensor("camera", -15), robots, blocks)
    assert obs[0] == pytest.approx(2 / 5, abs=1e-6)  # two robots for a B and a C block


def test_camera_zero_without_free_block():
    sensor = Sensor("camera", 0)
    assert read(sensor, [me(), *CAMERA_ROBOTS])[0] == 0.0
    # a zone block is not a free block
    assert read(sensor, [me(), *CAMERA_ROBOTS], [block(0.0, 2.0, state=ZONE, btype=B)])[0] == 0.0


def test_camera_counts_only_what_is_in_range():
    sensor = Sensor("camera", 0)
    far_robot = robot(0.1, 3.01)
    assert read(sensor, [me(), CAMERA_ROBOTS[0], far_robot], [block(0.0, 2.0, btype=B)])[0] == (
        pytest.approx(0.5))
    # a free block out of range neither counts nor makes the value non-zero
    assert read(sensor, [me(), CAMERA_ROBOTS[0]], [block(0.0, 3.01, btype=A)])[0] == 0.0
    assert read(sensor, [me(), CAMERA_ROBOTS[0]],
                [block(0.0, 2.0, btype=A), block(0.3, 3.01, btype=C)])[0] == pytest.approx(1.0)


# ---------------------------------------------------------------- construction zone


@pytest.mark.parametrize("direction", [0.0, math.pi / 2, math.pi, -2.3])
@pytest.mark.parametrize("d", [0.0, 1.5, 2.9])
def test_construction_sees_zone_blocks_all_around(direction, d):
    obs = read(Sensor("construction", 0), [me(0.8)], [block(direction, d, state=ZONE, btype=B)])
    assert obs[0] == pytest.approx(1.0 - (d / 3.0) ** 2, abs=1e-6)


def test_construction_uses_the_nearest_zone_block():
    blocks = [block(math.pi, 2.0, state=ZONE), block(math.pi / 2, 1.0, state=ZONE, corner=True),
              block(0.0, 0.2, state=FREE)]
    obs = read(Sensor("construction", 0), [me(), robot(-1.0, 0.1)], blocks)
    assert obs[0] == pytest.approx(1.0 - (1.0 / 3.0) ** 2, abs=1e-6)


def test_construction_zero_without_zone_or_out_of_range():
    sensor = Sensor("construction", 0)
    assert read(sensor, [me(), robot(1.0, 0.2)], [block(0.0, 0.3, state=FREE)])[0] == 0.0
    assert read(sensor, [facing_wall(0.1)])[0] == 0.0
    assert read(sensor, [me()], [block(2.0, 3.1, state=ZONE)])[0] == 0.0


# ---------------------------------------------------------------- sector block detector


def _hot(m: Morphology, rel_deg: float) -> int:
    """Index of the sector whose centre is `rel_deg` (degrees, relative to the heading)."""
    hits = [i for i, s in enumerate(m.sensors) if abs((s.bearing - rel_deg + 180) % 360 - 180) < 1e-6]
    assert len(hits) == 1
    return hits[0]


def test_sectors_3_one_hot_and_rotating_moves_the_hot_entry():
    m = get("sectors-3-r20")
    target = block(math.radians(60), 5.0)  # fixed in the world
    obs = read(m, [me(0.0)], [target])
    expected = np.zeros(3, np.float32)
    expected[_hot(m, 60)] = 1.0
    np.testing.assert_array_equal(obs, expected)
    # turning the robot 120° left puts the block at -60° relative, 120° right at 180°
    for turn, rel in ((120, -60), (-120, 180), (240, 180)):
        obs = read(m, [me(math.radians(turn))], [target])
        expected = np.zeros(3, np.float32)
        expected[_hot(m, rel)] = 1.0
        np.testing.assert_array_equal(obs, expected, err_msg=f"turn {turn}")


@pytest.mark.parametrize("name", ["sectors-3-r20", "sectors-6-r50", "sectors-10-r20"])
def test_sector_one_hot_for_a_block_in_each_sector(name):
    m = get(name)
    heading = 0.9
    for k, s in enumerate(m.sensors):
        obs = read(m, [me(heading)], [block(heading + math.radians(s.bearing), 6.0, corner=True)])
        expected = np.zeros(len(m), np.float32)
        expected[k] = 1.0
        np.testing.assert_array_equal(obs, expected, err_msg=s.label)


@pytest.mark.parametrize("n", [3, 6, 10])
def test_block_dead_ahead_lights_both_sectors_beside_the_heading(n):
    m = get(f"sectors-{n}-r20")
    obs = read(m, [me(-0.4)], [block(-0.4, 3.0)])
    half = 180.0 / n
    expected = np.zeros(n, np.float32)
    expected[[_hot(m, half), _hot(m, -half)]] = 1.0
    np.testing.assert_array_equal(obs, expected)


@pytest.mark.parametrize("r", [20, 50])
def test_sector_range(r):
    m = get(f"sectors-3-r{r}")
    arena = 2.0 * (r + 10.0)
    origin = (arena / 2, arena / 2)
    k = _hot(m, 60)
    robot0 = (*origin, 0.0)
    inside = read(m, [robot0], [block(math.radians(60), r - 0.01, origin=origin)], arena=arena)
    assert inside[k] == 1.0
    outside = read(m, [robot0], [block(math.radians(60), r + 0.01, origin=origin)], arena=arena)
    assert outside[k] == 0.0


def test_sector_sees_only_free_blocks():
    m = get("sectors-3-r20")
    obs = read(m, [me(), robot(math.radians(60), 0.5)], [block(math.radians(-60), 1.0, state=ZONE)])
    np.testing.assert_array_equal(obs, np.zeros(3, np.float32))
    # walls are within range of a robot next to one, but are not blocks
    np.testing.assert_array_equal(read(m, [facing_wall(0.5)]), np.zeros(3, np.float32))


# ---------------------------------------------------------------- a scene every type sees

# Robot 0 at the centre, heading 0.4. A free B block dead ahead at d = 0.5; a robot at +0.45 rad
# relative at d = 1.0 (outside the proximity cone, farther than the block); a C zone block
# behind at d = 1.5.
RICH_HEADING = 0.4
RICH_ROBOTS = [me(RICH_HEADING), robot(RICH_HEADING + 0.45, 1.0)]
RICH_BLOCKS = [block(RICH_HEADING, 0.5, btype=B), block(RICH_HEADING + math.pi, 1.5, state=ZONE, btype=C)]
RICH_SENSORS = {
    "proximity": (Sensor("proximity", 0), 0.5),
    "ultrasonic": (Sensor("ultrasonic", 0), ultrasonic_value(0.5)),
    "colour_proximity": (Sensor("colour_proximity", 0), 1.0 - 0.5 / 3.0),
    "colour_ranged": (Sensor("colour_ranged", 0), 0.4),
    "camera": (Sensor("camera", 0), 0.5),
    "construction": (Sensor("construction", 0), 1.0 - (1.5 / 3.0) ** 2),
    "sector": (Sensor("sector", 60, range=20.0, fov=TAU / 3), 1.0),
}


@pytest.mark.parametrize("kind", TYPES)
def test_rich_scene_each_type(kind):
    sensor, value = RICH_SENSORS[kind]
    assert read(sensor, RICH_ROBOTS, RICH_BLOCKS)[0] == pytest.approx(value, abs=1e-6)


def test_mixed_morphology_keeps_observation_order():
    # types interleaved and repeated, so grouping sensors by type must be undone exactly
    order = ["camera", "proximity", "construction", "sector", "proximity", "colour_ranged",
             "ultrasonic", "camera", "colour_proximity", "construction"]
    sensors = [RICH_SENSORS[k][0] for k in order]
    # a blind twin of each type (pointing backwards, away from the free block) between them
    blind = Sensor("proximity", 180)
    obs = read([blind, *sensors, blind], RICH_ROBOTS, RICH_BLOCKS)
    expected = [0.0, *(RICH_SENSORS[k][1] for k in order), 0.0]
    np.testing.assert_allclose(obs, expected, atol=1e-6)


@pytest.mark.parametrize("kind", TYPES)
def test_disabled_sensor_reads_zero_while_its_twin_reads_the_value(kind):
    sensor, value = RICH_SENSORS[kind]
    twins = Morphology("twins", (sensor, sensor))
    scene = make_scene(RICH_ROBOTS, RICH_BLOCKS)
    np.testing.assert_allclose(SensorBank(twins).read(scene)[0, 0], [value, value], atol=1e-6)
    np.testing.assert_allclose(SensorBank(twins.disabled(0)).read(scene)[0, 0], [0.0, value], atol=1e-6)
    np.testing.assert_allclose(SensorBank(twins.disabled(1)).read(scene)[0, 0], [value, 0.0], atol=1e-6)


def test_morphology_5_off_sensors_read_zero():
    blocks = [block(math.radians(b), 0.3) for b in (40, -40, 140, -140, 180, 90, -90)]
    blocks += [block(math.radians(60), 2.5, state=ZONE)]
    robots = [me(), robot(math.radians(-15), 0.6), robot(0.0, 0.05)]
    scene = make_scene(robots, blocks)
    m1, m5 = get(1), get(5)
    full = SensorBank(m1).read(scene)[0, 0]
    masked = SensorBank(m5).read(scene)[0, 0]
    flags = np.array(m5.flags)
    assert (full > 0).all()  # every sensor of morphology 1 sees something here
    np.testing.assert_array_equal(masked[flags], full[flags])
    np.testing.assert_array_equal(masked[~flags], 0.0)


def test_inactive_robot_reads_zeros():
    sensors = [s for s, _ in RICH_SENSORS.values()]
    obs = read(sensors, RICH_ROBOTS, RICH_BLOCKS, active=[False, True])
    np.testing.assert_array_equal(obs, np.zeros(len(sensors), np.float32))


def test_inactive_robot_is_not_seen():
    camera, _ = RICH_SENSORS["camera"]
    ranged = Sensor("colour_ranged", 0)
    robots = [me(), robot(0.0, 0.5)]
    assert read([camera, ranged], robots, [block(0.0, 2.0)])[1] == pytest.approx(0.8)
    obs = read([camera, ranged], robots, [block(0.0, 2.0)], active=[True, False])
    np.testing.assert_allclose(obs, [0.0, 0.2], atol=1e-6)  # no robot to count; the block is closest


# ---------------------------------------------------------------- nothing seen


ALL_TYPES_FAR = [Sensor("proximity", 0), Sensor("ultrasonic", 0), Sensor("colour_proximity", 0),
                 Sensor("colour_ranged", 0), Sensor("camera", 0), Sensor("construction", 0),
                 Sensor("sector", 60, range=5.0, fov=TAU / 3)]


def test_nothing_in_range_reads_zero_for_every_type():
    robots = [me(), robot(0.0, 6.0)]
    blocks = [block(0.0, 7.0), block(1.0, 5.5, state=ZONE), block(math.radians(60), 5.2)]
    obs = read(ALL_TYPES_FAR, robots, blocks)
    np.testing.assert_array_equal(obs, np.zeros(len(ALL_TYPES_FAR), np.float32))
    # and with nothing but walls
    np.testing.assert_array_equal(read(ALL_TYPES_FAR, [me()]), np.zeros(len(ALL_TYPES_FAR), np.float32))


def _block_at_cone_edge(axis, half, side, outside, eps=0.01, centre=1.1):
    """A face-on block whose angular extent ends `eps` outside (or inside) the cone's `side` edge."""
    extent = math.atan2(HS, centre - HS)  # angular half-width seen from robot 0's centre
    direction = axis + side * (half + extent + (eps if outside else -eps))
    x, y = at(direction, centre)
    return (x, y, direction, FREE, A)


def _robot_at_cone_edge(axis, half, side, outside, eps=0.01, centre=0.8):
    direction = axis + side * (half + math.asin(RADIUS / centre) + (eps if outside else -eps))
    return (*at(direction, centre), 0.0)


EDGE_SENSORS = {
    "proximity": Sensor("proximity", 40),
    "ultrasonic": Sensor("ultrasonic", -90),
    "colour_proximity": Sensor("colour_proximity", 0),
    "colour_ranged": Sensor("colour_ranged", 15),
    "sector": Sensor("sector", 60, range=20.0, fov=TAU / 3),
}


@pytest.mark.parametrize("side", [1, -1], ids=["left-edge", "right-edge"])
@pytest.mark.parametrize("kind", list(EDGE_SENSORS))
def test_block_just_outside_the_cone_is_not_seen(kind, side):
    sensor = EDGE_SENSORS[kind]
    heading = 0.7
    axis, half = heading + math.radians(sensor.bearing), 0.5 * sensor.fov_rad
    inside = read(sensor, [me(heading)], [_block_at_cone_edge(axis, half, side, outside=False)])
    assert inside[0] > 0.0
    outside = read(sensor, [me(heading)], [_block_at_cone_edge(axis, half, side, outside=True)])
    assert outside[0] == 0.0


@pytest.mark.parametrize("side", [1, -1], ids=["left-edge", "right-edge"])
@pytest.mark.parametrize("kind", ["proximity", "ultrasonic", "colour_ranged"])
def test_robot_just_outside_the_cone_is_not_seen(kind, side):
    sensor = EDGE_SENSORS[kind]
    heading = -1.2
    axis, half = heading + math.radians(sensor.bearing), 0.5 * sensor.fov_rad
    inside = read(sensor, [me(heading), _robot_at_cone_edge(axis, half, side, outside=False)])
    assert inside[0] > 0.0
    outside = read(sensor, [me(heading), _robot_at_cone_edge(axis, half, side, outside=True)])
    assert outside[0] == 0.0


@pytest.mark.parametrize("side", [1, -1], ids=["left-edge", "right-edge"])
def test_camera_ignores_robots_and_blocks_just_outside_its_cone(side):
    sensor = Sensor("camera", -15)
    heading = 2.0
    axis, half = heading + math.radians(-15), 0.75
    centre_block = block(axis, 2.0, btype=A)
    centre_robot = robot(axis, 1.0)
    for outside, value in ((False, 1.0), (True, 0.0)):
        edge_robot = _robot_at_cone_edge(axis, half, side, outside)
        assert read(sensor, [me(heading), edge_robot], [centre_block])[0] == pytest.approx(value)
        edge_block = _block_at_cone_edge(axis, half, side, outside)
        assert read(sensor, [me(heading), centre_robot], [edge_block])[0] == pytest.approx(value)


# ---------------------------------------------------------------- output format over random scenes


def _random_scene(rng, n_worlds=3, n_robots=15, n_blocks=15):
    robot_xy = rng.uniform(0.5, ARENA - 0.5, (n_worlds, n_robots, 2))
    btype = rng.integers(0, 3, (n_worlds, n_blocks)).astype(np.int8)
    return Scene(robot_xy=robot_xy, robot_angle=rng.uniform(-np.pi, np.pi, (n_worlds, n_robots)),
                 robot_active=rng.random((n_worlds, n_robots)) < 0.9, robot_radius=RADIUS,
                 block_xy=rng.uniform(1.0, ARENA - 1.0, (n_worlds, n_blocks, 2)),
                 block_angle=rng.uniform(-np.pi, np.pi, (n_worlds, n_blocks)),
                 block_state=rng.integers(0, 3, (n_worlds, n_blocks)).astype(np.int8),
                 block_type=btype, block_need=btype.astype(np.int32) + 1, block_size=BLOCK,
                 width=ARENA, height=ARENA, wall_inset=WALL)


def _world(scene: Scene, b: int) -> Scene:
    def one(x):
        return x[b:b + 1]

    return Scene(one(scene.robot_xy), one(scene.robot_angle), one(scene.robot_active),
                 scene.robot_radius, one(scene.block_xy), one(scene.block_angle),
                 one(scene.block_state), one(scene.block_type), one(scene.block_need),
                 scene.block_size, scene.width, scene.height, scene.wall_inset)


@pytest.mark.parametrize("name", ["1", "2", "3", "4", "5", "sectors-3-r20", "sectors-10-r50"])
def test_output_is_float32_in_unit_interval_and_worlds_are_independent(name):
    m = get(name)
    rng = np.random.default_rng(7)
    scene = _random_scene(rng)
    obs = SensorBank(m).read(scene)
    assert obs.dtype == np.float32
    assert obs.shape == (3, 15, len(m))
    assert np.all((obs >= 0.0) & (obs <= 1.0))
    assert np.count_nonzero(obs) > 0  # the random scenes are not all blind
    np.testing.assert_array_equal(obs[~scene.robot_active], 0.0)
    for b in range(3):
        np.testing.assert_array_equal(SensorBank(m).read(_world(scene, b))[0], obs[b])
