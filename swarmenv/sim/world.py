"""One pymunk world: arena walls, top-down ground friction, force-limited differential-drive robots."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import pymunk

__all__ = ["RobotSpec", "World"]


Poses = Sequence | None
"""Positions ``[n, 2]`` or angles ``[n]`` of bodies to add, or ``None`` (the origin, facing +x)."""


@dataclass(frozen=True)
class RobotSpec:
    """Physical parameters of a differential-drive robot."""

    radius: float = 0.15
    """Body radius in metres."""
    mass: float = 0.7
    """Mass in kilograms."""
    max_speed: float = 0.5
    """Speed in m/s with both wheels at full drive."""
    wheel_base: float = 0.225
    """Distance between the wheels in metres."""
    max_force: float = 5.0
    """Largest force the drive can exert (N): what the robot can push with."""
    friction: float = 0.5
    """Surface friction coefficient of the robot's shell."""


class World:
    """A ``pymunk.Space`` with walls, ground friction and robots driven through control bodies.

    Ground friction is top-down, as in pymunk's tank example: every dynamic body is tied
    to the static body (or to its kinematic control body, for robots) by a ``PivotJoint``
    and a ``GearJoint`` with ``max_bias = 0``, so the joints only cancel velocity, with at
    most ``max_force``.
    """

    def __init__(self, width: float, height: float, *, iterations: int = 10,
                 wall_thickness: float = 0.05, control_space: pymunk.Space | None = None,
                 walls: bool = True) -> None:
        self.width = float(width)
        self.height = float(height)
        self.wall_thickness = float(wall_thickness)
        # Control bodies live in a space that is never stepped: their joints only read their
        # velocity (anchors at the centre, max_bias 0), and many worlds can share one such
        # space so that all their drives are set in one bulk call.
        self.control_space = pymunk.Space() if control_space is None else control_space
        self.space = pymunk.Space()
        self.space.iterations = iterations
        self.space.gravity = (0.0, 0.0)
        static = self.space.static_body
        corners = [(0, 0), (width, 0), (width, height), (0, height)] if walls else []
        for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
            seg = pymunk.Segment(static, a, b, wall_thickness)
            seg.friction = 0.0
            self.space.add(seg)
        self.robots: list[pymunk.Body] = []
        self.controls: list[pymunk.Body] = []
        self.drives: list[tuple[pymunk.PivotJoint, pymunk.GearJoint]] = []
        self.blocks: list[pymunk.Body] = []
        self._joints: set[pymunk.Constraint] = set()
        """The constraints this world added to its space and has not removed: what a release
        looks up (``Space.constraints`` builds a list of thousands on every call)."""

    def add_robot(self, spec: RobotSpec, position: tuple[float, float] | None = None,
                  angle: float | None = None) -> int:
        """Add a robot and its control body; returns the robot's index.

        Without a pose the robot starts at the origin; batches place many robots at once
        with :meth:`swarmenv.sim.batch.WorldBatch.place`, which is much faster.
        """
        return self.add_robots(spec, 1, _one(position), _one(angle)).start

    def add_robots(self, spec: RobotSpec, n: int, positions: Poses = None, angles: Poses = None) -> range:
        """Add ``n`` robots and their control bodies (at ``positions`` ``[n, 2]`` and
        ``angles`` ``[n]``, else at the origin facing +x); returns their indices.

        The same space as ``n`` calls of :meth:`add_robot`, added in the same order (so it
        steps the same), but each kind of part is made for all robots before the next:
        adding to a space allocates between parts made one robot at a time and scatters
        them over the heap, while made kind by kind each kind's C structs lie side by side
        and the solver, walking them all every sub-step, misses the cache far less (the
        1000-robot terrain's physics: 2.6-2.9 -> 2.0 ms a step).
        """
        moment = pymunk.moment_for_circle(spec.mass, 0.0, spec.radius)
        bodies = _posed([pymunk.Body(spec.mass, moment) for _ in range(n)], positions, angles)
        shapes = [pymunk.Circle(body, spec.radius) for body in bodies]
        # the control body's pose never matters: its joints act at the centres, bias-free
        controls = [pymunk.Body(body_type=pymunk.Body.KINEMATIC) for _ in range(n)]
        pivots = [pymunk.PivotJoint(c, b, (0, 0), (0, 0)) for c, b in zip(controls, bodies, strict=True)]
        gears = [pymunk.GearJoint(c, b, 0.0, 1.0) for c, b in zip(controls, bodies, strict=True)]
        first = len(self.robots)
        for body, shape, control, pivot, gear in zip(bodies, shapes, controls, pivots, gears, strict=True):
            shape.friction = spec.friction
            _bias_free(pivot, gear)
            pivot.max_force = spec.max_force
            # A wheel pushing with max_force at half the wheel base bounds the turning torque.
            gear.max_force = spec.max_force * spec.wheel_base / 2
            self.control_space.add(control)
            self.space.add(body, shape, pivot, gear)
            self._joints.update((pivot, gear))
            self.drives.append((pivot, gear))
        self.robots += bodies
        self.controls += controls
        return range(first, len(self.robots))

    def add_block(self, size: float, mass: float, position: tuple[float, float] | None,
                  angle: float | None, friction_force: float, friction_torque: float,
                  surface_friction: float = 0.5) -> int:
        """Add a square block held by ground friction; returns the block's index."""
        return self.add_blocks(size, mass, [friction_force], [friction_torque], surface_friction,
                               _one(position), _one(angle)).start

    def add_blocks(self, size: float, mass: float, friction_forces: Sequence[float],
                   friction_torques: Sequence[float], surface_friction: float = 0.5,
                   positions: Poses = None, angles: Poses = None) -> range:
        """Add square blocks held by ground friction, one a friction force and torque, made
        kind by kind as in :meth:`add_robots`; returns their indices among the blocks."""
        moment = pymunk.moment_for_box(mass, (size, size))
        bodies = _posed([pymunk.Body(mass, moment) for _ in friction_forces], positions, angles)
        shapes = [pymunk.Poly.create_box(body, (size, size)) for body in bodies]
        return self._add_held(bodies, shapes, friction_forces, friction_torques, surface_friction)

    def add_disc(self, radius: float, mass: float, position: tuple[float, float] | None,
                 friction_force: float, friction_torque: float,
                 surface_friction: float = 0.5) -> int:
        """Add a round object held by ground friction; returns its index among the blocks."""
        at = (0.0, 0.0) if position is None else position  # a new body's own place
        return self.add_discs(radius, mass, [at], friction_force, friction_torque, surface_friction).start

    def add_discs(self, radius: float, mass: float, positions: Sequence, friction_force: float,
                  friction_torque: float, surface_friction: float = 0.5) -> range:
        """Add round objects at ``positions`` ``[n, 2]``, held by ground friction, made kind by
        kind as in :meth:`add_robots`; returns their indices among the blocks."""
        moment = pymunk.moment_for_circle(mass, 0.0, radius)
        bodies = _posed([pymunk.Body(mass, moment) for _ in positions], positions, None)
        shapes = [pymunk.Circle(body, radius) for body in bodies]
        n = len(bodies)
        return self._add_held(bodies, shapes, [friction_force] * n, [friction_torque] * n,
                              surface_friction)

    def _add_held(self, bodies: list[pymunk.Body], shapes: list[pymunk.Shape],
                  forces: Sequence[float], torques: Sequence[float], surface_friction: float) -> range:
        """Add bodies whose ground friction ties them to the static body (see the class)."""
        if not len(forces) == len(torques):
            raise ValueError(f"{len(forces)} friction forces need as many torques; got {len(torques)}")
        static = self.space.static_body
        pivots = [pymunk.PivotJoint(static, body, (0, 0), (0, 0)) for body in bodies]
        gears = [pymunk.GearJoint(static, body, 0.0, 1.0) for body in bodies]
        first = len(self.blocks)
        for body, shape, pivot, gear, force, torque in zip(bodies, shapes, pivots, gears, forces, torques,
                                                           strict=True):
            shape.friction = surface_friction
            _bias_free(pivot, gear)
            pivot.max_force = force
            gear.max_force = torque
            self.space.add(body, shape, pivot, gear)
            self._joints.update((pivot, gear))
        self.blocks += bodies
        return range(first, len(self.blocks))

    def add_obstacle(self, xy: tuple[float, float], radius: float) -> None:
        """A static round obstacle."""
        shape = pymunk.Circle(self.space.static_body, radius, offset=xy)
        shape.friction = 0.0
        self.space.add(shape)

    def retire_robot(self, index: int, park: tuple[float, float]) -> None:
        """Take a robot out of play: it stops colliding and waits at ``park``."""
        body = self.robots[index]
        for shape in body.shapes:
            shape.sensor = True
        body.position = park
        body.velocity = (0.0, 0.0)

    def freeze_robot(self, index: int) -> None:
        """Take a robot out of play where it is (it fell): it stops colliding, its drive lets
        go and it stays still. The body stays in the space, so batches keep their layout."""
        body = self.robots[index]
        for shape in body.shapes:
            shape.sensor = True
        self._remove(self.drives[index], set(self.space.constraints))
        body.velocity = (0.0, 0.0)
        body.angular_velocity = 0.0

    def freeze_block(self, index: int, position: tuple[float, float], angle: float) -> None:
        """Make a block static at the given pose (it never moves again)."""
        body = self.blocks[index]
        # robots' grips may have been removed already; any joint on it goes, ours or not
        self._remove(body.constraints, set(self.space.constraints))
        body.body_type = pymunk.Body.STATIC
        body.position = position
        body.angle = angle
        self.space.reindex_shapes_for_body(body)

    def pin(self, a: pymunk.Body, b: pymunk.Body, world_point: tuple[float, float],
            max_force: float = float("inf"), rigid: bool = True) -> tuple[pymunk.Constraint, ...]:
        """Join two bodies at a world point (a gripper or an attachment).

        ``rigid`` also locks their relative angle, so a robot holding a block cannot swing
        into it; the two bodies stop colliding with each other while joined.
        """
        pivot = pymunk.PivotJoint(a, b, world_point)
        pivot.max_force = max_force
        pivot.collide_bodies = False
        joints: tuple[pymunk.Constraint, ...] = (pivot,)
        if rigid:
            gear = pymunk.GearJoint(a, b, b.angle - a.angle, 1.0)
            gear.max_force = max_force
            gear.collide_bodies = False
            joints = (pivot, gear)
        self.space.add(*joints)
        self._joints.update(joints)
        return joints

    def unpin(self, joints: tuple[pymunk.Constraint, ...]) -> None:
        """Remove joints made by :meth:`pin` (those already gone are skipped)."""
        self._remove(joints, self._joints)

    def _remove(self, joints, present) -> None:
        """Remove those of ``joints`` that are in ``present`` (the space's, or a subset of them)."""
        for joint in list(joints):
            if joint in present:
                self._joints.discard(joint)
                self.space.remove(joint)

    def step(self, dt: float, substeps: int = 1) -> None:
        """Advance the physics by ``dt`` seconds in ``substeps`` equal sub-steps."""
        h = dt / substeps
        for _ in range(substeps):
            self.space.step(h)


def _bias_free(*joints: pymunk.Constraint) -> None:
    """Joints that only cancel velocity: ``max_bias = 0`` clamps their error correction away.

    Chipmunk still works out every joint's correction rate, ``1 − error_bias ** dt``, each
    sub-step before clamping it: with ``error_bias = 0`` that power is a shortcut (``pow``
    returns 0 at once) instead of a full one, and, the rate being clamped to nothing either
    way, the joint acts to the bit as before (a pivot's zero bias keeps the signs its error
    gave it, a gear's is always +0)."""
    for joint in joints:
        joint.max_bias = 0.0
        joint.error_bias = 0.0


def _one(value) -> list | None:
    return None if value is None else [value]


def _posed(bodies: list[pymunk.Body], positions: Poses, angles: Poses) -> list[pymunk.Body]:
    """``bodies`` put at their poses, before they are added: where a shape enters the space's
    spatial index shapes the index, and so the order contacts are solved in."""
    for name, values in (("positions", positions), ("angles", angles)):
        if values is not None and len(values) != len(bodies):
            raise ValueError(f"{len(bodies)} bodies need {len(bodies)} {name}; got {len(values)}")
    for k, body in enumerate(bodies):
        if positions is not None:
            body.position = (float(positions[k][0]), float(positions[k][1]))
        if angles is not None:
            body.angle = float(angles[k])
    return bodies
