"""The batched terrain: the assembly core's s-bots on the gap / bridge / pushing arena, B worlds at once."""

from __future__ import annotations

import numpy as np
import pymunk

from swarmenv.envs.assembly.core import ACTION_SIZE, IDLE, AssemblyCore
from swarmenv.envs.terrain.config import TerrainEnvConfig
from swarmenv.sensing.ahead import objects_ahead
from swarmenv.sensing.proximity import cone_proximity
from swarmenv.sim.batch import WorldBatch
from swarmenv.sim.ground import SensorCache
from swarmenv.sim.support import Falls
from swarmenv.sim.terrain import build_terrain, light_bearing, make_world
from swarmenv.sim.world import World

__all__ = ["TERRAIN_ACTION_SIZE", "TerrainCore"]

TERRAIN_ACTION_SIZE = ACTION_SIZE + 1
"""The assembly action (13), then the tracks' bearing under the turret (1)."""


class TerrainCore(AssemblyCore):
    """s-bots crossing a bridge and a gap and pushing objects toward a light, in ``n_worlds`` worlds.

    Everything of :class:`AssemblyCore` (grippers, LEDs, camera, messages), on the arena of
    :func:`swarmenv.sim.terrain.build_terrain`: the ground sensors read its ground codes,
    the light sensor its point light, its round objects are the worlds' blocks, and after
    every step's physics (``substeps`` sub-steps of ``dt``, then the grips' load check)
    :class:`swarmenv.sim.support.Falls` drops the entities that are not supported, as in
    the terrain's calibration (``tests/test_terrain_physics.py``). A fallen robot is
    terminated from then on, its actions are ignored, its LEDs go off, and other robots'
    proximity sensors no longer see it.

    Actions per robot, ``[B, R, 14]``: those of :class:`AssemblyCore`, then the bearing
    (radians) of the tracks under the turret, counter-clockwise from its front: the tracks
    drive the robot that way, the turret (gripper, LEDs, sensors) keeps its heading, and a
    difference between the tracks still turns the robot. Gripped robots turning their
    tracks one way can all push their entity one way (as a shovel pushes an object).
    """

    action_size = TERRAIN_ACTION_SIZE
    idle_action = np.concatenate([IDLE, [0.0]])

    def __init__(self, config: TerrainEnvConfig, n_worlds: int = 1) -> None:
        super().__init__(config, n_worlds)
        self.config: TerrainEnvConfig = config
        self.terrain = build_terrain(config.terrain)
        self.n_objects = len(self.terrain.objects)

    # ----------------------------------------------------------- arena hooks
    def _world(self, controls: pymunk.Space) -> World:
        return make_world(self.terrain, self.config.bot, controls)

    def _object_starts(self) -> np.ndarray:
        return self.terrain.objects

    def _start(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Positions in the start zone at the left end, apart from each other, facing the light."""
        cfg = self.config
        x0, y0, x1, y1 = self.terrain.start
        m = cfg.bot.radius + cfg.start_margin
        lo, hi = np.array([x0 + m, y0 + m]), np.array([x1 - m, y1 - m])
        if not (hi >= lo).all():
            raise ValueError(f"the start zone {self.terrain.start} is too small for robots of radius "
                             f"{cfg.bot.radius:g} m {cfg.start_margin:g} m inside it (start_margin)")
        gap = 2 * cfg.bot.radius + cfg.start_gap
        xy = np.empty((self.n_robots, 2))
        for k in range(self.n_robots):  # at reset only
            for _ in range(10000):
                p = rng.uniform(lo, hi)
                if k == 0 or np.min(np.linalg.norm(xy[:k] - p, axis=1)) >= gap:
                    xy[k] = p
                    break
            else:
                raise ValueError(f"no room for {self.n_robots} robots {cfg.start_gap:g} m apart in the "
                                 f"start zone {self.terrain.start}; use fewer robots or a wider arena")
        light = self.terrain.light_for(xy)
        to_light = np.arctan2(light[..., 1] - xy[:, 1], light[..., 0] - xy[:, 0])
        return xy, to_light + cfg.heading_noise * rng.standard_normal(self.n_robots)

    def _pull(self) -> None:
        super()._pull()
        obj = self.io.blocks()
        self.objects = obj[..., WorldBatch.fields["pos"]]  # [B, O, 2]
        self.object_angle = obj[..., WorldBatch.fields["angle"]]

    def _reset_state(self) -> None:
        self.falls = Falls(self.bots, self.terrain.ground, self.config.foot)
        self._under = SensorCache()  # the ground codes of robots that have not moved, kept
        self.object_start = self.objects.copy()
        self.pushed = np.zeros((self.n_worlds, self.n_objects), dtype=bool)
        self.pushed_at = np.full((self.n_worlds, self.n_objects), np.nan)

    def _idle(self) -> np.ndarray:
        return self.falls.fallen

    def _track_angle(self, act: np.ndarray) -> np.ndarray:
        return self.angle + act[..., ACTION_SIZE]

    def _after_physics(self) -> None:
        self.falls.check(self.pos)  # the fallen robots' LEDs go off with them (SBots.fall)

    def _outcome(self) -> tuple[np.ndarray, np.ndarray]:
        cfg = self.config
        moved = self.objects[..., 0] - self.object_start[..., 0]
        new = ~self.pushed & (moved >= cfg.push_distance)
        self.pushed |= new
        self.pushed_at[new] = self.t * cfg.dt
        standing = ~self.falls.fallen
        return cfg.push_reward * new.sum(1)[:, None] * standing, self.falls.fallen.copy()

    # ------------------------------------------------------------- read-outs
    @property
    def fallen(self) -> np.ndarray:
        """Robots that have fallen ``[B, R]``."""
        return self.falls.fallen

    def _ground(self) -> np.ndarray:
        """Ground codes ``[B, R, 4]`` under the front, back, left and right sensors."""
        return self.terrain.ground.sensors(self.pos, self.angle, self.config.terrain.ground_reach,
                                           cache=self._under)

    def _light(self) -> np.ndarray:
        bearing = light_bearing(self.pos, self.angle, self.terrain.light_for(self.pos))
        return np.stack([np.cos(bearing), np.sin(bearing)], -1)

    def _proximity(self) -> np.ndarray:
        """The 8 proximity cones ``[B, R, 8]``: standing robots, the walls and the objects."""
        cfg = self.config
        return cone_proximity(self.pos, self.angle, cfg.bot.radius, cfg.proximity_range,
                              (cfg.terrain.length, cfg.terrain.width), present=~self.falls.fallen,
                              circles=self.objects, circle_radius=cfg.terrain.object_diameter / 2,
                              reflectivity=cfg.object_reflectivity,
                              wall_inset=self.worlds[0].wall_thickness, cache=self._near)

    def object_ahead(self) -> np.ndarray:
        """Whether an object is detected ahead ``[B, R]``: its rim within ``object_range`` of
        the robot's rim, the bearing of its centre within ``object_cone`` of the front."""
        cfg = self.config
        return objects_ahead(self.pos, self.angle, self.objects, cfg.bot.radius,
                             cfg.terrain.object_diameter / 2, cfg.object_range, cfg.object_cone,
                             (cfg.terrain.length, cfg.terrain.width))

    def _parts(self) -> list[np.ndarray]:
        return [*super()._parts(), self.object_ahead(), self.falls.fallen]

    def infos(self) -> dict[str, np.ndarray]:
        """The assembly infos, then per world ``pushed`` (objects pushed so far), ``pushed_at``
        (``[B, O]``: the time in s each object counted as pushed, NaN if not yet) and
        ``casualties`` (robots fallen so far)."""
        return {**super().infos(), "pushed": self.pushed.sum(1), "pushed_at": self.pushed_at.copy(),
                "casualties": self.falls.casualties}

    def place(self, robot_xy: np.ndarray, robot_angle: np.ndarray,
              object_xy: np.ndarray | None = None) -> None:
        """Put the robots at poses ``[B, R, 2]``, ``[B, R]`` and, if given, the objects at
        ``[B, O, 2]`` (their pushes then count from there): set-ups for tests and experiments.
        Grips stay as they were; call it before closing any."""
        obj = self.objects.copy() if object_xy is None else np.asarray(object_xy, dtype=np.float64)
        angle = self.object_angle.copy() if object_xy is None else np.zeros(obj.shape[:2])
        self.io.place(np.asarray(robot_xy, dtype=np.float64), np.asarray(robot_angle, dtype=np.float64),
                      obj, angle)
        self._pull()
        if object_xy is not None:
            self.object_start = self.objects.copy()
