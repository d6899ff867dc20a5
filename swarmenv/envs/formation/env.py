"""Formation control as a PettingZoo parallel env and as a batched env (one core, two faces).

## Description
Holonomic disc robots (radius 0.1 m) in an open or walled plane, optionally with round
obstacles and a goal, hold a formation (``shared/spec/formation.md``; Navarro's survey):
physicomimetic triangular or square lattices, or chain formations (line, column, wedge,
diamond). Robots may drop out mid-episode (``dropouts`` in the config, or ``remove``).

## Action space
Per agent ``Box(-1, 1, (2,), float32)``: the velocity (vx, vy) in units of ``v_max`` in the
shared world frame; norms above 1 are scaled down to 1; NaN raises ``ValueError``.

## Observation space
Per agent ``Box(-inf, inf, (1 + 4·max_neighbours + 6,), float32)``: own id; for the closest
``max_neighbours`` neighbours within the sensing radius (default 1.5·R) the tuple
(present, range m, bearing rad, id), optionally noisy; then (present, range, bearing) of the
goal and of the nearest obstacle surface. Bearings are in the world frame.

## Rewards
Shared: minus the formation's error each step (``infos['error']``).

## Episode end
A robot that drops out terminates (and leaves ``agents``); all truncate after ``lifetime``.

## Info
``nn_error`` (mean |nearest-neighbour distance − R| / R), ``angle_error`` (lattices,
degrees from multiples of 60° or 90°) or ``chain_error`` (chains, distance from the place
beside the friend, over R), ``error``, ``formed``, ``formed_at``, ``in_formation`` (share of
steps in formation since first formed), ``distance`` (mean path length: the energy proxy),
``active``, ``step``.

## Arguments
``swarmenv.parallel_env("formation", robots=N, formation="triangle", render_mode=None,
**config)`` with the fields of :class:`FormationConfig` (``robots`` is ``n_robots``).

## Version history
- v0: first release.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from swarmenv.envs.formation.config import make_config
from swarmenv.envs.formation.core import FormationCore
from swarmenv.sim.render import Circle, Frame, Renderer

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


def _config(robots: int | None, config: dict[str, Any]):
    if robots is not None:
        config = {**config, "n_robots": robots}
    return make_config(**config)


class BatchedFormationEnv:
    """The batched face: ``n_worlds`` worlds, arrays in and out."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(self, n_worlds: int = 1, robots: int | None = None,
                 render_mode: str | None = None, **config: Any) -> None:
        self.config = _config(robots, config)
        self.core = FormationCore(self.config, n_worlds)
        self.n_worlds, self.n_robots = n_worlds, self.config.n_robots
        self._renderer = Renderer(render_mode)

    def reset(self, seed=None) -> np.ndarray:
        """New random starts; ``obs[B, R, O]``."""
        return self.core.reset(seed)

    def step(self, actions: np.ndarray):
        """``actions[B, R, 2]`` → ``obs, rewards, terminated, truncated, infos``."""
        return self.core.step(actions)

    def remove(self, world: int, robot: int) -> None:
        """A robot drops out now."""
        self.core.remove(world, robot)

    def render(self, world: int = 0) -> np.ndarray | None:
        """Draw one world."""
        return self._renderer.draw(formation_frame(self.core, world))

    def close(self) -> None:
        """Close any window."""
        self._renderer.close()


class FormationEnv(ParallelEnv):
    """The PettingZoo face (see the module card)."""

    metadata = {"render_modes": ["human", "rgb_array"], "name": "formation_v0", "render_fps": 10,
                "is_parallelizable": True}

    def __init__(self, robots: int | None = None, render_mode: str | None = None,
                 **config: Any) -> None:
        self._batch = BatchedFormationEnv(1, robots, render_mode, **config)
        self.config, self.core = self._batch.config, self._batch.core
        self.render_mode = render_mode
        self.possible_agents = [f"robot_{i}" for i in range(self.config.n_robots)]
        self.agents: list[str] = []
        self._obs_space = spaces.Box(-np.inf, np.inf, (self.config.obs_size,), np.float32)
        self._act_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self._rng = np.random.default_rng()

    @functools.cache  # noqa: B019 - spaces must be the same object each call
    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_space

    @functools.cache  # noqa: B019
    def action_space(self, agent: str) -> spaces.Box:
        return self._act_space

    def _info(self, infos, agents) -> dict:
        one = {k: np.asarray(v)[0].item() for k, v in infos.items()}
        return {a: dict(one) for a in agents}

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
            world_seed = int(seed)
        else:
            world_seed = int(self._rng.integers(0, 2**63 - 1))
        obs = self.core.reset([world_seed])
        self.agents = list(self.possible_agents)
        return ({a: obs[0, i] for i, a in enumerate(self.agents)},
                self._info(self.core.metrics(), self.agents))

    def remove(self, agent: str) -> None:
        """``agent`` drops out: it terminates at the next step."""
        self.core.remove(0, self.possible_agents.index(agent))

    def step(self, actions: dict[str, np.ndarray]):
        if not self.agents:
            raise RuntimeError("the episode is over; call reset() to start a new one")
        missing = [a for a in self.agents if a not in actions]
        unknown = sorted(set(actions) - set(self.agents))
        if missing or unknown:
            raise KeyError(f"actions must have one entry per live agent; unknown: {unknown}, "
                           f"missing: {missing}")
        arr = np.zeros((1, self.config.n_robots, 2))
        for a in self.agents:
            arr[0, self.possible_agents.index(a)] = np.asarray(actions[a], dtype=np.float64)
        was = set(self.agents)
        obs, rew, _, trunc, infos = self.core.step(arr)
        idx = {a: i for i, a in enumerate(self.possible_agents)}
        gone = {a for a in was if not self.core.active[0, idx[a]]}
        live = [a for a in self.agents]
        out = ({a: obs[0, idx[a]] for a in live}, {a: float(rew[0, idx[a]]) for a in live},
               {a: a in gone for a in live}, {a: bool(trunc[0, idx[a]]) for a in live},
               self._info(infos, live))
        self.agents = [] if trunc[0].all() else [a for a in live if a not in gone]
        return out

    def render(self) -> np.ndarray | None:
        return None if self.render_mode is None else self._batch.render(0)

    def close(self) -> None:
        self._batch.close()
