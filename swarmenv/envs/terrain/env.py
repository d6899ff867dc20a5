"""The gap / bridge / pushing terrain as a PettingZoo parallel env and as a batched env (one core, two faces).

## Description
The three-task scenario of *Parallel Task Execution, Morphology Control and Scalability in
a Swarm of Self-Assembling Robots* (``docs/self-assembly.md``): the s-bots of the
``assembly`` env (grippers, LED ring, camera, messages) start at the left end of a walled
arena, facing a point light beyond its right end. On the way lie a 50 cm hole bridged by
pairs of pipes (reflective floor on both sides, a bar code before each pipe), a 22 cm gap,
and round objects in front of a 30 cm reflective band. An entity (robots gripped together)
whose centre of mass is not supported by floor or pipes falls: its robots are casualties.
``terrain-basic`` is the 8 m × 2 m arena; ``terrain-scalable`` with ``robots=n`` is 8 m ×
n/5 m with n/10 bridges and n/5 objects (n a multiple of 10).

## Action space
Per agent ``Box(14,)``: the assembly env's 13 (tracks left, right in [−1, 1]; gripper
> 0.5 closed; 8 LED colour codes 0..3; a symbol 0..31 or −1 for the robot that gripped me
last and one for the robot I grip), then the bearing of the tracks under the turret in
radians (counter-clockwise from the front, in [−π, π]): the tracks drive that way while
the turret keeps its heading, so gripped robots can push their entity one way. NaN
raises ``ValueError`` naming the agent. A fallen robot's actions are ignored.

## Observation space
Per agent ``Box(-inf, inf, (21 + 4·camera_seen,), float32)``, 117 values with the default
24 camera entries (``k`` = ``camera_seen``):

- ``[0:4]`` ground codes under the front, back, left and right sensors (at the rim):
  0 floor, 1 hole, 2 reflective floor, 3 left-pipe bar code, 4 right-pipe bar code, 5 pipe;
- ``[4:6]`` cos and sin of the light's bearing in the robot's frame;
- ``[6:14]`` 8 proximity cones of 45°, sector 0 ahead, counter-clockwise (1 at contact, 0 at
  ``proximity_range`` or more, for the closest part of a standing robot, a wall or an object
  inside the cone; objects read as robots at their gap / ``object_reflectivity``);
- ``[14:14+4k]`` the camera's closest lit LED sectors (present, range m, bearing rad, colour);
- ``[14+4k:16+4k]`` gripper (gripping, robots gripping me);
- ``[16+4k:18+4k]`` symbols received this step + 1 (from the robot I grip, from those gripping me);
- ``[18+4k]`` symbols queued to send;
- ``[19+4k]`` object ahead: 1 while an object's rim is within ``object_range`` (0.15 m) of
  the robot's rim with its centre within ``object_cone`` (30°) of the front, else 0;
- ``[20+4k]`` fallen: 1 once the robot has fallen, else 0.

## Rewards
Each standing robot gets ``push_reward`` (1) for each object that counts as pushed at that
step, 0 otherwise. An object counts as pushed once its centre has moved ``push_distance``
(30 cm) toward the light (+x) from its start, across the reflective band.

## Episode end
A robot that falls terminates (it leaves ``agents``; in the batched face ``terminated`` is
true for it from then on). All truncate after ``lifetime`` steps (6000 s for
``terrain-basic``, 1500 s for ``terrain-scalable``).

## Info
The assembly env's ``connections``, ``entities``, ``broken``, ``step``, and ``pushed``
(objects pushed so far), ``pushed_at`` (one entry per object: the time in s it counted as
pushed, NaN if not yet) and ``casualties`` (robots fallen so far). The batched face also
has them as arrays: ``pushed[B, O]``, ``pushed_at[B, O]``, ``casualties[B]``, ``fallen[B, R]``.

## Arguments
``swarmenv.parallel_env("terrain-basic", robots=4, render_mode=None, **config)`` and
``swarmenv.parallel_env("terrain-scalable", robots=n, ...)`` with the fields of
:class:`TerrainEnvConfig` (``robots`` is ``n_robots``; ``terrain`` a ``TerrainConfig`` or a
dict of its fields); ``swarmenv.batched_env(id, n_worlds=B, ...)`` for the batched face.

## Version history
- v0: first release.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from swarmenv.envs.assembly.env import ACTION_HIGH as ASSEMBLY_HIGH
from swarmenv.envs.assembly.env import ACTION_LOW as ASSEMBLY_LOW
from swarmenv.envs.assembly.env import draw_sbots
from swarmenv.envs.common import BatchedFace, with_robots
from swarmenv.envs.parallel import OneWorldParallelEnv
from swarmenv.envs.terrain.config import make_config
from swarmenv.envs.terrain.core import TerrainCore
from swarmenv.sim.ground import FLOOR, GROUND_RGB
from swarmenv.sim.render import Circle, Frame, Polygon

__all__ = ["ACTION_HIGH", "ACTION_LOW", "BatchedTerrainEnv", "TerrainEnv", "terrain_frame"]

ACTION_LOW = np.concatenate([ASSEMBLY_LOW, [-np.pi]]).astype(np.float32)
ACTION_HIGH = np.concatenate([ASSEMBLY_HIGH, [np.pi]]).astype(np.float32)
OBJECT_RGB = (190, 60, 50)
"""How objects are drawn."""
FALLEN_RGB = (110, 70, 70)
"""How fallen robots are drawn (standing ones are light grey)."""


def terrain_frame(core: TerrainCore, world: int = 0) -> Frame:
    """What to draw for one world: the ground map (floor, holes, reflective floor, bar codes,
    pipes), the objects, the robots and their lit LED sectors."""
    cfg = core.config.terrain
    frame = Frame(cfg.length, cfg.width)
    floor = np.array([[0.0, 0.0], [cfg.length, 0.0], [cfg.length, cfg.width], [0.0, cfg.width]])
    frame.polygons.append(Polygon(floor, GROUND_RGB[FLOOR], outline=GROUND_RGB[FLOOR]))
    frame.polygons += core.terrain.ground.polygons()
    for xy, a in zip(core.objects[world], core.object_angle[world], strict=True):
        frame.circles.append(Circle(tuple(xy), cfg.object_diameter / 2, float(a), OBJECT_RGB))
    draw_sbots(frame, core, world, [FALLEN_RGB if f else (200, 200, 200) for f in core.fallen[world]])
    frame.caption = (f"t={core.t * core.config.dt:.1f}s  pushed={int(core.pushed[world].sum())}/"
                     f"{core.n_objects}  casualties={int(core.fallen[world].sum())}")
    return frame


class BatchedTerrainEnv(BatchedFace):
    """The batched face: ``n_worlds`` worlds, arrays in and out."""

    def __init__(self, n_worlds: int = 1, robots: int | None = None, render_mode: str | None = None,
                 layout: str = "basic", **config: Any) -> None:
        self.config = with_robots(lambda **c: make_config(layout, **c), robots, config)
        self.core = TerrainCore(self.config, n_worlds)
        self.n_worlds, self.n_robots = n_worlds, self.config.n_robots
        self._renderer_for(render_mode, terrain_frame)

    @property
    def pushed(self) -> np.ndarray:
        """Which objects count as pushed ``[B, O]``."""
        return self.core.pushed

    @property
    def pushed_at(self) -> np.ndarray:
        """When each object counted as pushed, in s ``[B, O]`` (NaN if not yet)."""
        return self.core.pushed_at

    @property
    def casualties(self) -> np.ndarray:
        """Robots fallen so far in each world ``[B]``."""
        return self.core.falls.casualties

    @property
    def fallen(self) -> np.ndarray:
        """Robots that have fallen ``[B, R]``."""
        return self.core.fallen


class TerrainEnv(OneWorldParallelEnv):
    """The PettingZoo face (see the module card)."""

    metadata = {"render_modes": ["human", "rgb_array"], "name": "terrain_v0", "render_fps": 10,
                "is_parallelizable": True}

    def __init__(self, robots: int | None = None, render_mode: str | None = None,
                 layout: str = "basic", **config: Any) -> None:
        batch = BatchedTerrainEnv(1, robots, render_mode, layout, **config)
        self.render_mode = render_mode
        self._setup(batch, spaces.Box(-np.inf, np.inf, (batch.config.obs_size,), np.float32),
                    spaces.Box(ACTION_LOW, ACTION_HIGH, dtype=np.float32))
