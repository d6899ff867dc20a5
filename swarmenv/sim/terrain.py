"""The gap / bridge / object-pushing arena: dimensions, builder (basic and scalable), light and objects."""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass

import numpy as np
import pymunk

from swarmenv.sim.ground import HOLE, LEFT_BAR, REFLECTIVE, RIGHT_BAR, GroundMap, Rect
from swarmenv.sim.sbot import SBotSpec
from swarmenv.sim.world import World

__all__ = ["Terrain", "TerrainConfig", "build_terrain", "light_bearing", "make_world",
           "object_friction", "scalable_config"]

_BOT = SBotSpec()


@dataclass(frozen=True)
class TerrainConfig:
    """Every number of the three-task arena (docs/self-assembly.md). Robots go along +x."""

    length: float = 8.0
    """Arena length along x in metres; robots start at the left end, the light is beyond the right."""
    width: float = 2.0
    """Arena width along y in metres."""
    start: tuple[float, float] = (0.1, 1.0)
    """Robots start between these x (m), facing the light."""
    light_distance: float = 1.0
    """The point light is this far (m) beyond the arena's right end, half-way across."""
    light_line: bool = False
    """The light is a row of lights along the far end, straight ahead (+x) from everywhere, not
    one point half-way across: the scalable arena's, whose robots use every bridge and object
    instead of all heading for the middle."""
    bridge_x: float = 2.0
    """Where the bridged hole begins along x (m); it runs the whole width."""
    bridge_hole: float = 0.5
    """Length of the bridged hole along x (m)."""
    bridges: int = 1
    """Bridges (pairs of pipes) over that hole, one at the middle of each equal share of the width."""
    pipe_diameter: float = 0.08
    """Diameter of a pipe (m)."""
    pipe_spacing: float = 0.175
    """Distance between the centre lines of a bridge's two pipes (m)."""
    reflective_before: float = 0.2
    """Reflective floor before the bridged hole, the whole width (m along x)."""
    reflective_after: float = 0.2
    """Reflective floor after the bridged hole, the whole width (m along x)."""
    barcode_length: float = 0.08
    """Bar code in front of each pipe, ending at the hole: its length along x (m)."""
    barcode_width: float = 0.1
    """Width of a bar code across the arena, centred on its pipe (m)."""
    gap_x: float = 4.0
    """Where the narrow gap begins along x (m); it runs the whole width."""
    gap: float = 0.22
    """Length of the narrow gap along x (m)."""
    band_x: float = 6.0
    """Where the reflective band behind the objects begins along x (m)."""
    band: float = 0.3
    """Length of that band along x (m): an object pushed across it is done."""
    objects: int = 2
    """Round objects just in front of the band, one at the middle of each equal share of the width."""
    object_diameter: float = 0.2
    """Diameter of an object (m)."""
    object_mass: float = 1.0
    """Mass of an object (kg)."""
    object_needs: int = 4
    """Robots pushing together that an object's ground friction yields to."""
    friction_margin: float = 0.5
    """An object's ground friction is (needs − margin) robots' drive force."""
    object_torque_arm: float = 0.067
    """An object's ground friction torque is its friction force times this arm (m; 2/3 of the
    radius, a disc pressing evenly on the floor)."""
    object_surface_friction: float = 0.5
    """Friction coefficient between an object and a robot's shell."""
    ground_reach: float = 0.058
    """The ground sensors read this far (m) from a robot's centre: at the rim of its body."""

    def __post_init__(self) -> None:
        for name in ("bridges", "objects", "object_needs"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 0:
                raise ValueError(f"config field {name!r} must be a non-negative integer, got {value!r}")
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.type == "float" and not (math.isfinite(value) and value >= 0):
                raise ValueError(f"config field {f.name!r} must be a non-negative number, got {value!r}")
        # the features in the order the robots meet them, each inside the arena
        stops = [("start", self.start[0]), ("start end", self.start[1]),
                 ("reflective before the bridge", self.bridge_x - self.reflective_before),
                 ("bridged hole", self.bridge_x),
                 ("reflective after the bridge", self.bridge_x + self.bridge_hole + self.reflective_after),
                 ("gap", self.gap_x), ("gap end", self.gap_x + self.gap),
                 ("objects", self.band_x - self.object_diameter), ("band end", self.band_x + self.band),
                 ("arena end", self.length)]
        for (a, xa), (b, xb) in itertools.pairwise(stops):
            if not xa <= xb:
                raise ValueError(f"the {a} (x = {xa:g}) must come before the {b} (x = {xb:g})")
        share = self.width / max(self.bridges, 1)
        if self.pipe_spacing + self.pipe_diameter > share or self.barcode_width > self.pipe_spacing:
            raise ValueError(f"{self.bridges} bridges of pipes {self.pipe_spacing:g} m apart and bar "
                             f"codes {self.barcode_width:g} m wide do not fit {self.width:g} m")
        if self.objects and self.object_diameter > self.width / self.objects:
            raise ValueError(f"{self.objects} objects of {self.object_diameter:g} m do not fit "
                             f"{self.width:g} m")


def scalable_config(n: int, base: TerrainConfig = TerrainConfig()) -> TerrainConfig:
    """The scalability arena for ``n`` robots: ``n/5`` m wide, ``n/10`` bridges, ``n/5``
    objects and a row of lights along its far end, everything else as ``base`` (``n = 10`` is
    the basic arena with that light)."""
    if not isinstance(n, int) or n < 10 or n % 10:
        raise ValueError(f"the scalable arena needs a positive multiple of 10 robots, got {n!r}")
    return dataclasses.replace(base, width=n / 5, bridges=n // 10, objects=n // 5, light_line=True)


@dataclass(frozen=True)
class Terrain:
    """A built arena: its floor, its light and where its objects start."""

    config: TerrainConfig
    """The dimensions it was built from."""
    ground: GroundMap
    """The floor: holes, reflective floor, bar codes and pipes."""
    light: np.ndarray
    """Position of the point light ``[2]``."""
    objects: np.ndarray
    """Start positions of the objects ``[O, 2]``."""
    bridges: np.ndarray
    """Middle of each bridge across the arena (y, m) ``[b]``: its pipes lie ±pipe_spacing/2 off."""

    def light_for(self, pos: np.ndarray) -> np.ndarray:
        """Where the light is for robots at ``pos[..., 2]``: the point, or, for a row of lights,
        the one straight ahead of each."""
        if not self.config.light_line:
            return self.light
        out = np.empty_like(pos, dtype=np.float64)
        out[..., 0], out[..., 1] = self.light[0], pos[..., 1]
        return out

    @property
    def start(self) -> Rect:
        """Where robots start, ``(x0, y0, x1, y1)``."""
        return (self.config.start[0], 0.0, self.config.start[1], self.config.width)


def _spread(count: int, width: float) -> np.ndarray:
    """The middles of ``count`` equal shares of ``width``."""
    return (np.arange(count) + 0.5) * width / max(count, 1)


def build_terrain(cfg: TerrainConfig = TerrainConfig()) -> Terrain:
    """The arena of ``cfg``: from the start, a bridged hole with reflective floor on both
    sides and a bar code before each pipe (left or right pipe, as seen heading for the
    light), then the narrow gap, then the objects in front of a reflective band."""
    w = cfg.width
    b0, b1 = cfg.bridge_x, cfg.bridge_x + cfg.bridge_hole
    regions: list[tuple[int, Rect]] = [
        (REFLECTIVE, (b0 - cfg.reflective_before, 0.0, b0, w)),
        (REFLECTIVE, (b1, 0.0, b1 + cfg.reflective_after, w)),
        (REFLECTIVE, (cfg.band_x, 0.0, cfg.band_x + cfg.band, w)),
    ]
    bridges = _spread(cfg.bridges, w)
    pipes = []
    half = cfg.barcode_width / 2
    for y in bridges:
        for code, side in ((LEFT_BAR, 1.0), (RIGHT_BAR, -1.0)):  # the left pipe has the larger y
            yp = y + side * cfg.pipe_spacing / 2
            regions.append((code, (b0 - cfg.barcode_length, yp - half, b0, yp + half)))
            pipes.append(((b0, yp), (b1, yp), cfg.pipe_diameter))
    regions += [(HOLE, (b0, 0.0, b1, w)), (HOLE, (cfg.gap_x, 0.0, cfg.gap_x + cfg.gap, w))]
    objects = np.stack([np.full(cfg.objects, cfg.band_x - cfg.object_diameter / 2),
                        _spread(cfg.objects, w)], -1)
    return Terrain(cfg, GroundMap(cfg.length, w, regions, pipes),
                   np.array([cfg.length + cfg.light_distance, w / 2]), objects, bridges)


def light_bearing(pos: np.ndarray, angle: np.ndarray, light: np.ndarray) -> np.ndarray:
    """Bearing of the light from robots at ``pos[..., 2]`` heading ``angle[...]``, in their
    own frame (radians in [−π, π), counter-clockwise from the front)."""
    d = np.asarray(light, dtype=np.float64) - pos
    b = np.arctan2(d[..., 1], d[..., 0]) - angle
    return (b + np.pi) % (2 * np.pi) - np.pi


def object_friction(cfg: TerrainConfig, bot: SBotSpec = _BOT) -> float:
    """Ground friction of an object (N): ``object_needs`` s-bots pushing at full force move
    it, one fewer cannot."""
    return (cfg.object_needs - cfg.friction_margin) * bot.drive_force


def make_world(terrain: Terrain, bot: SBotSpec = _BOT,
               control_space: pymunk.Space | None = None) -> World:
    """A walled world of the arena's size with its objects in place (as blocks); the
    caller adds the robots."""
    cfg = terrain.config
    world = World(cfg.length, cfg.width, control_space=control_space)
    force = object_friction(cfg, bot)
    world.add_discs(cfg.object_diameter / 2, cfg.object_mass, terrain.objects, force,
                    force * cfg.object_torque_arm, cfg.object_surface_friction)
    return world
