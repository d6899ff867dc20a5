"""Formation control as a PettingZoo parallel env and as a batched env (one core, two faces).

## Description
Holonomic disc robots (radius 0.1 m) in an open or walled plane, optionally with round
obstacles and a goal, hold a formation (``docs/formations.md``; Navarro's survey):
physicomimetic triangular or square lattices, or chain formations (line, column, wedge,
diamond). Robots may drop out mid-episode (``dropouts`` in the config, or ``remove``).

## Action space
Per agent ``Box(-1, 1, (2,), float32)``: the velocity (vx, vy) in units of ``v_max`` in the
shared world frame; norms above 1 are scaled down to 1; NaN raises ``ValueError``.

## Observation space
Per agent ``Box(-inf, inf, (1 + 4·max_neighbours + 6,), float32)``: own id (in the batched
face, −1 in the rows of robots that dropped out); for the closest ``max_neighbours``
neighbours within the sensing radius (default 1.5·R) the tuple
(present, range m, bearing rad, id), optionally noisy; then (present, range, bearing) of the
goal and of the nearest obstacle surface. Bearings are in the world frame.

## Rewards
Shared: minus the formation's error each step (``infos['error']``).

## Episode end
A robot that drops out terminates (and leaves ``agents``); all truncate after ``lifetime``.

## Info
``nn_error`` (mean |nearest-neighbour distance − R| / R), ``angle_error`` (lattices,
degrees from multiples of 60° or 90°) or ``chain_error`` (chains: mean distance of the
robots from the places of the formation of as many robots, best matched, over R; roles are
not fixed) and ``worst_error`` (chains: the farthest robot's), ``error``, ``formed``
(lattices: ``nn_error`` < ``formed_error`` and ``angle_error`` < ``formed_angle``; chains:
``chain_error`` < ``formed_error`` and ``worst_error`` < ``formed_worst``), ``formed_at``,
``in_formation`` (share of steps in formation since first formed), ``distance`` (mean path
length: the energy proxy), ``active``, ``step``.

## Arguments
``swarmenv.parallel_env("formation", robots=N, formation="triangle", render_mode=None,
**config)`` with the fields of :class:`FormationConfig` (``robots`` is ``n_robots``).

## Version history
- v0: first release.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from swarmenv.envs.common import BatchedFace, with_robots
from swarmenv.envs.formation.config import make_config
from swarmenv.envs.formation.core import FormationCore
from swarmenv.envs.parallel import OneWorldParallelEnv
from swarmenv.sim.render import Circle, Frame

__all__ = ["BatchedFormationEnv", "FormationEnv", "formation_frame"]


def formation_frame(core: FormationCore, world: int = 0) -> Frame:
    """What to draw for one world: robots (dropped ones hidden) and the arena."""
    cfg = core.config
    frame = Frame(cfg.arena_side, cfg.arena_side)
    centre = cfg.arena_side / 2
    for x, y, r in cfg.obstacles:
        frame.circles.append(Circle((centre + x, centre + y), r, 0.0, (90, 90, 90)))
    if cfg.goal is not None:
        frame.circles.append(Circle((centre + cfg.goal[0], centre + cfg.goal[1]), 0.15, 0.0,
                                    (40, 170, 60)))
    for r in np.nonzero(core.active[world])[0]:
        colour = (210, 40, 40) if r == 0 else (40, 90, 220)
        frame.circles.append(Circle(tuple(core.pos[world, r]), cfg.robot_radius, 0.0, colour))
    m = core.metrics()
    frame.caption = f"t={core.t}  error={m['error'][world]:.3f}"
    return frame


class BatchedFormationEnv(BatchedFace):
    """The batched face: ``n_worlds`` worlds, arrays in and out."""

    def __init__(self, n_worlds: int = 1, robots: int | None = None,
                 render_mode: str | None = None, **config: Any) -> None:
        self.config = with_robots(make_config, robots, config)
        self.core = FormationCore(self.config, n_worlds)
        self.n_worlds, self.n_robots = n_worlds, self.config.n_robots
        self._renderer_for(render_mode, formation_frame)

    def remove(self, world: int, robot: int) -> None:
        """A robot drops out now."""
        self.core.remove(world, robot)


class FormationEnv(OneWorldParallelEnv):
    """The PettingZoo face (see the module card)."""

    metadata = {"render_modes": ["human", "rgb_array"], "name": "formation_v0", "render_fps": 10,
                "is_parallelizable": True}

    def __init__(self, robots: int | None = None, render_mode: str | None = None,
                 **config: Any) -> None:
        batch = BatchedFormationEnv(1, robots, render_mode, **config)
        self.render_mode = render_mode
        self._setup(batch, spaces.Box(-np.inf, np.inf, (batch.config.obs_size,), np.float32),
                    spaces.Box(-1.0, 1.0, (2,), np.float32))

    def remove(self, agent: str) -> None:
        """``agent`` drops out now: it is reported terminated at the next step."""
        self.core.remove(0, self._index[agent])
