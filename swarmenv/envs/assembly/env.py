"""s-bot self-assembly as a PettingZoo parallel env and as a batched env (one core, two faces).

## Description
Simulated s-bots (``docs/self-assembly.md``) in a walled 2 m arena with a
10 cm × 10 cm dark seeding patch at its centre, which they start facing. They connect by
closing their grippers on each other's rings, light their 8 LED sectors to open connection
slots, see lit sectors within 0.5 m, and send 5-bit symbols to the robots they are
connected to at 0.8 bit/s (``bandwidth``; None for instant). Nothing about connections is
fixed when the world is built. SWARMORPH-script controllers drive it.

## Action space
Per agent ``Box(13,)``: tracks (left, right in [−1, 1]); gripper (> 0.5 closed); 8 LED
colour codes (0 off, 1 red, 2 green, 3 blue; rounded); a symbol (0..31, rounded, −1 none)
for the robot that gripped me last and one for the robot I grip. NaN raises ``ValueError``.

## Observation space
Per agent ``Box(-inf, inf, (115,), float32)`` with the default 24 camera entries: ground
sensors (front, back, left, right; 1 on the dark patch), light bearing (cos, sin), 8
proximity cones of 45° (the closest part of a robot or wall in each: 1 at contact, 0 at
0.15 m or more), the camera's closest lit sectors
(present, range m, bearing rad, colour), gripper (gripping, robots gripping me), symbols
received this step (+1; from the robot I grip, from those gripping me), symbols queued.

## Rewards
0: morphology growth is judged by the connection graph (``core.graph()``) against a target.

## Episode end
All agents truncate after ``lifetime`` steps.

## Info
``connections``, ``entities`` (of two or more robots), ``broken`` (overloaded grips), ``step``.

## Arguments
``swarmenv.parallel_env("assembly", robots=N, render_mode=None, **config)`` with the fields
of :class:`AssemblyConfig` (``robots`` is ``n_robots``).

## Version history
- v0: first release.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

from swarmenv.envs.assembly.config import make_config
from swarmenv.envs.assembly.core import AssemblyCore
from swarmenv.envs.common import BatchedFace, with_robots
from swarmenv.envs.parallel import OneWorldParallelEnv
from swarmenv.sim.render import Circle, Frame, Polygon
from swarmenv.sim.sbot import LED_RGB

__all__ = ["ACTION_HIGH", "ACTION_LOW", "AssemblyEnv", "BatchedAssemblyEnv", "assembly_frame",
           "draw_sbots"]

ACTION_LOW = np.array([-1, -1, 0] + [0] * 8 + [-1, -1], dtype=np.float32)
ACTION_HIGH = np.array([1, 1, 1] + [3] * 8 + [31, 31], dtype=np.float32)


def draw_sbots(frame: Frame, core: AssemblyCore, world: int = 0,
               colours: Sequence[tuple[int, int, int]] | None = None) -> None:
    """Add one world's robots (in ``colours``, one a robot; light grey by default) and their
    lit LED sectors to ``frame``."""
    bots = core.bots[world]
    r = core.config.bot.radius
    for i in range(core.n_robots):
        xy, a = core.pos[world, i], core.angle[world, i]
        colour = (200, 200, 200) if colours is None else colours[i]
        frame.circles.append(Circle(tuple(xy), r, float(a), colour))
        for s in np.nonzero(bots.leds[i])[0]:
            at = a + s * np.pi / 4
            dot = xy + 0.75 * r * np.array([np.cos(at), np.sin(at)])
            frame.circles.append(Circle(tuple(dot), 0.2 * r, float(at), LED_RGB[int(bots.leds[i, s])]))


def assembly_frame(core: AssemblyCore, world: int = 0) -> Frame:
    """What to draw for one world: the patch, robots, lit LED sectors and connections."""
    cfg = core.config
    frame = Frame(cfg.arena, cfg.arena)
    c, h = cfg.arena / 2, cfg.patch / 2
    frame.polygons.append(Polygon(np.array([[c - h, c - h], [c + h, c - h], [c + h, c + h], [c - h, c + h]]),
                                  (40, 40, 40)))
    draw_sbots(frame, core, world)
    frame.caption = f"t={core.t * cfg.dt:.1f}s  connections={len(core.bots[world].graph())}"
    return frame


class BatchedAssemblyEnv(BatchedFace):
    """The batched face: ``n_worlds`` worlds, arrays in and out."""

    def __init__(self, n_worlds: int = 1, robots: int | None = None,
                 render_mode: str | None = None, **config: Any) -> None:
        self.config = with_robots(make_config, robots, config)
        self.core = AssemblyCore(self.config, n_worlds)
        self.n_worlds, self.n_robots = n_worlds, self.config.n_robots
        self._renderer_for(render_mode, assembly_frame)


class AssemblyEnv(OneWorldParallelEnv):
    """The PettingZoo face (see the module card)."""

    metadata = {"render_modes": ["human", "rgb_array"], "name": "assembly_v0", "render_fps": 10,
                "is_parallelizable": True}

    def __init__(self, robots: int | None = None, render_mode: str | None = None,
                 **config: Any) -> None:
        batch = BatchedAssemblyEnv(1, robots, render_mode, **config)
        self.render_mode = render_mode
        self._setup(batch, spaces.Box(-np.inf, np.inf, (batch.config.obs_size,), np.float32),
                    spaces.Box(ACTION_LOW, ACTION_HIGH, dtype=np.float32))
