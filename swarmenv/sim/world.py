"""One pymunk world: arena walls, top-down ground friction, force-limited differential-drive robots."""

from __future__ import annotations

from dataclasses import dataclass

import pymunk

__all__ = ["RobotSpec", "World"]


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
        body = pymunk.Body(spec.mass, pymunk.moment_for_circle(spec.mass, 0.0, spec.radius))
        if position is not None:
            body.position = position
        if angle is not None:
            body.angle = angle
        shape = pymunk.Circle(body, spec.radius)
        shape.friction = spec.friction
        # the control body's pose never matters: its joints act at the centres, bias-free
        control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        pivot = pymunk.PivotJoint(control, body, (0, 0), (0, 0))
        pivot.max_bias = 0.0
        pivot.max_force = spec.max_force
        gear = pymunk.GearJoint(control, body, 0.0, 1.0)
        gear.max_bias = 0.0
        # A wheel pushing with max_force at half the wheel base bounds the turning torque.
        gear.max_force = spec.max_force * spec.wheel_base / 2
        self.control_space.add(control)
        self.space.add(body, shape, pivot, gear)
        self._joints.update((pivot, gear))
        self.robots.append(body)
        self.controls.append(control)
        self.drives.append((pivot, gear))
        return len(self.robots) - 1

    def add_block(self, size: float, mass: float, position: tuple[float, float] | None,
                  angle: float | None, friction_force: float, friction_torque: float,
                  surface_friction: float = 0.5) -> int:
        """Add a square block held by ground friction; returns the block's index."""
        body = pymunk.Body(mass, pymunk.moment_for_box(mass, (size, size)))
        return self._add_held(body, pymunk.Poly.create_box(body, (size, size)), position, angle,
                              friction_force, friction_torque, surface_friction)

    def add_disc(self, radius: float, mass: float, position: tuple[float, float] | None,
                 friction_force: float, friction_torque: float,
                 surface_friction: float = 0.5) -> int:
        """Add a round object held by ground friction; returns its index among the blocks."""
        body = pymunk.Body(mass, pymunk.moment_for_circle(mass, 0.0, radius))
        return self._add_held(body, pymunk.Circle(body, radius), position, None,
                              friction_force, friction_torque, surface_friction)

    def _add_held(self, body: pymunk.Body, shape: pymunk.Shape,
                  position: tuple[float, float] | None, angle: float | None,
                  friction_force: float, friction_torque: float, surface_friction: float) -> int:
        """Add a body whose ground friction ties it to the static body (see the class)."""
        if position is not None:
            body.position = position
        if angle is not None:
            body.angle = angle
        shape.friction = surface_friction
        static = self.space.static_body
        pivot = pymunk.PivotJoint(static, body, (0, 0), (0, 0))
        pivot.max_bias = 0.0
        pivot.max_force = friction_force
        gear = pymunk.GearJoint(static, body, 0.0, 1.0)
        gear.max_bias = 0.0
        gear.max_force = friction_torque
        self.space.add(body, shape, pivot, gear)
        self._joints.update((pivot, gear))
        self.blocks.append(body)
        return len(self.blocks) - 1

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
