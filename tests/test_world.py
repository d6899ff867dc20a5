"""World building: robots and held bodies added many at once step exactly as added one by one."""

from __future__ import annotations

import numpy as np
import pymunk
import pytest

from swarmenv.sim.world import RobotSpec, World

SPEC = RobotSpec(radius=0.1, max_force=3.0)


def _crowd(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` poses packed so that bodies touch and push each other from the first step."""
    return rng.uniform(0.5, 1.5, (n, 2)), rng.uniform(-np.pi, np.pi, n)


def _run(world: World, rng: np.random.Generator, steps: int = 300) -> np.ndarray:
    """Drive the robots at random and return every body's pose after each step."""
    out = []
    for _ in range(steps):
        for control in world.controls:
            control.velocity = tuple(rng.uniform(-0.5, 0.5, 2))
            control.angular_velocity = float(rng.uniform(-2, 2))
        world.step(0.1, 4)
        out.append([(*b.position, b.angle) for b in world.robots + world.blocks])
    return np.array(out)


def test_robots_discs_and_blocks_added_at_once_step_as_added_one_by_one():
    rng = np.random.default_rng(3)
    robot_xy, robot_angle = _crowd(rng, 12)
    disc_xy, _ = _crowd(rng, 5)
    block_xy, block_angle = _crowd(rng, 3)
    forces, torques = [0.5, 1.0, 8.0], [0.1, 0.2, 1.0]

    one = World(2.0, 2.0)
    for xy, a in zip(robot_xy, robot_angle, strict=True):
        one.add_robot(SPEC, tuple(xy), float(a))
    for xy in disc_xy:
        one.add_disc(0.1, 0.4, tuple(xy), 2.0, 0.2)
    for xy, a, f, t in zip(block_xy, block_angle, forces, torques, strict=True):
        one.add_block(0.2, 0.5, tuple(xy), float(a), f, t)

    many = World(2.0, 2.0)
    assert many.add_robots(SPEC, 12, robot_xy, robot_angle) == range(12)
    assert many.add_discs(0.1, 0.4, disc_xy, 2.0, 0.2) == range(5)
    assert many.add_blocks(0.2, 0.5, forces, torques, positions=block_xy, angles=block_angle) == range(5, 8)

    a, b = _run(one, np.random.default_rng(9)), _run(many, np.random.default_rng(9))
    assert np.abs(a[-1] - a[0]).max() > 0.1  # they moved and collided
    np.testing.assert_array_equal(a, b)
    assert len(many.drives) == 12 and len(many.controls) == 12
    assert len(many.space.constraints) == 2 * (12 + 5 + 3)


def test_bodies_added_with_the_wrong_number_of_poses_or_frictions_name_the_counts():
    world = World(2.0, 2.0)
    with pytest.raises(ValueError, match="3 bodies need 3 positions; got 2"):
        world.add_robots(SPEC, 3, positions=np.zeros((2, 2)))
    with pytest.raises(ValueError, match="2 bodies need 2 angles; got 1"):
        world.add_blocks(0.2, 0.5, [1.0, 1.0], [0.1, 0.1], angles=[0.0])
    with pytest.raises(ValueError, match="2 friction forces need as many torques; got 1"):
        world.add_blocks(0.2, 0.5, [1.0, 1.0], [0.1])
    assert world.robots == [] and world.blocks == [] and len(world.space.bodies) == 0


def test_velocity_only_joints_skip_their_error_bias_and_act_to_the_bit_as_with_pymunks_default():
    rng = np.random.default_rng(5)
    robot_xy, robot_angle = _crowd(rng, 12)
    disc_xy, _ = _crowd(rng, 4)
    worlds = []
    for _ in range(2):
        w = World(2.0, 2.0)
        w.add_robots(SPEC, 12, robot_xy, robot_angle)
        w.add_discs(0.1, 0.4, disc_xy, 2.0, 0.2)
        worlds.append(w)
    default = pymunk.PivotJoint(pymunk.Body(), pymunk.Body(), (0, 0)).error_bias
    joints = list(worlds[1].space.constraints)
    assert len(joints) == 2 * 16 and all(j.error_bias == 0.0 and j.max_bias == 0.0 for j in joints)
    for j in joints:
        j.error_bias = default  # as pymunk makes them
    a, b = _run(worlds[0], np.random.default_rng(2)), _run(worlds[1], np.random.default_rng(2))
    assert np.abs(a[-1] - a[0]).max() > 0.1
    np.testing.assert_array_equal(a, b)
