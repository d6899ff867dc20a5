"""Collective construction as a PettingZoo parallel env and as a batched env (one core, two faces).

## Description
A team of differential-drive robots in a walled, top-down arena pushes square blocks
together into at most three *construction zones* (Putter & Nitschke; Watson & Nitschke;
``docs/construction.md``). Blocks of type A, B and C need 1, 2 and 3 robots: their
ground friction is ``(k − 0.5)·F_robot``, so fewer robots cannot move them. Robots attach to
the side of a free block they touch; a free block that comes within 0.35 m of another
block while pushed by the robots it needs *connects*: it snaps flush to that block's side
and becomes static, and both join a zone. At level 3 a schema decides which block types
may join which sides.

Each step: the robots drive (force-limited, through control bodies), physics advances,
pushed blocks connect, then the sensors read and robots whose front touches a free block
attach to it. A robot arriving at speed carries momentum, so its impact can shove a heavy
block by a few centimetres; steady pushing by fewer robots than a block needs never moves it.

## Action space
Per agent ``Box(0, 1, (2,), float32)``: left and right wheel outputs. Wheel drive is
``2·o − 1``; both wheels at 1 drive forward at the top speed (0.5 m/s), both at 0.5 stand
still. Values outside [0, 1] are clipped; NaN or infinite values raise ``ValueError``.

## Observation space
Per agent ``Box(0, 1, (n_sensors,), float32)``, one entry per sensor of the morphology, in
the morphology's order (``env.morphology.labels``). Each sensor is a cone reading the
closest object (see the sensor table in docs/construction.md): proximity, ultrasonic, colour proximity,
colour ranged (a code: A 0.2, B 0.4, C 0.6, robot 0.8, wall 1.0), low-res camera,
construction zone and sector block detectors. 0 means nothing seen; disabled sensors
(morphology 5's flags, damage) always read 0.

## Rewards
Cooperative and shared: every step every robot gets the change in team fitness, so a
robot's summed reward over a lifetime equals the lifetime's fitness
``F = (0.3·n_A + 0.6·n_B + 1.0·n_C) / (0.3·N_A + 0.6·N_B + 1.0·N_C)``
(the ``watson`` preset uses the minimal-sensor study's equation instead).

## Episode end
No termination. Truncation after ``lifetime`` steps (1000 = 100 s; ``watson``: 120).

## Info
Every agent's info holds the world's ``fitness``, ``n_A``, ``n_B``, ``n_C`` (blocks in
zones), ``zones`` and ``step``.

## Arguments
``swarmenv.parallel_env("construction-level3", morphology=3, render_mode=None, **config)``
where ``morphology`` is an ID (1–5), a name (``"sectors-3-r20"``) or a ``Morphology``, and
``config`` overrides fields of :class:`ConstructionConfig` (unknown keys are errors).
``swarmenv.batched_env(env_id, n_worlds=B, ...)`` gives the batched face: ``reset(seed)``
returns ``obs[B, R, I]`` and ``step(actions[B, R, 2])`` returns arrays.

``reset(seed, options={"layout": Layout(...)})`` starts from a hand-made layout.

## Version history
- v0: first release.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

from swarmenv.envs.construction.blocks import corners
from swarmenv.envs.construction.config import ConstructionConfig, make_config
from swarmenv.envs.construction.core import ConstructionCore
from swarmenv.envs.construction.layout import Layout
from swarmenv.envs.parallel import OneWorldParallelEnv
from swarmenv.morphologies import Morphology
from swarmenv.sim.render import Circle, Frame, Polygon, Renderer

__all__ = ["BatchedConstructionEnv", "ConstructionEnv", "construction_frame"]

_FREE_COLOURS = ((40, 90, 220), (40, 170, 60), (210, 40, 40))
_ZONE_COLOURS = ((120, 140, 190), (120, 170, 130), (180, 120, 120))


def construction_frame(core: ConstructionCore, world: int = 0) -> Frame:
    """What to draw for one world of a construction core."""
    cfg = core.config
    frame = Frame(cfg.width, cfg.height)
    for k in range(core.n_blocks):
        state = core.block_state[world, k]
        if state == 0:
            continue
        palette = _FREE_COLOURS if state == 1 else _ZONE_COLOURS
        frame.polygons.append(Polygon(
            corners(core.block_xy[world, k], core.block_angle[world, k], cfg.block_size),
            palette[core.block_type[world, k]]))
    for r in range(core.n_robots):
        attached = core.robot_block[world, r] >= 0
        frame.circles.append(Circle(tuple(core.robot_xy[world, r]), cfg.robot_radius,
                                    float(core.robot_angle[world, r]),
                                    (250, 160, 30) if attached else (200, 200, 200)))
    fit = core.fitness()[world]
    frame.caption = f"t={core.t}  fitness={fit:.3f}"
    return frame


class BatchedConstructionEnv:
    """The batched face: ``n_worlds`` worlds of one task, arrays in and out."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(self, preset: str | ConstructionConfig = "level3", n_worlds: int = 1,
                 morphology: int | str | Morphology = 3, render_mode: str | None = None,
                 threads: int = 1, **config: Any) -> None:
        """``threads`` steps the worlds' physics in that many groups at once (same results)."""
        self.config = make_config(preset, **config)
        self.core = ConstructionCore(self.config, morphology, n_worlds, threads)
        self.morphology = self.core.morphology
        self.n_worlds = self.core.n_worlds
        self.n_robots = self.config.n_robots
        self.n_obs = self.morphology.n_sensors
        self.render_mode = render_mode
        self._renderer = Renderer(render_mode, fps=self.metadata["render_fps"])

    def reset(self, seed: int | Sequence[int] | None = None,
              layouts: Sequence[Layout] | None = None) -> np.ndarray:
        """New layouts (one seed per world, an int spread over them, or given); ``obs[B, R, I]``."""
        return self.core.reset(seed, layouts)

    def step(self, actions: np.ndarray):
        """``actions[B, R, 2]`` → ``obs, rewards, terminated, truncated, infos`` (arrays)."""
        return self.core.step(actions)

    def fitness(self) -> np.ndarray:
        """Current team fitness of every world ``[B]``."""
        return self.core.fitness()

    def counts(self) -> np.ndarray:
        """Blocks of each type in zones ``[B, 3]``."""
        return self.core.counts()

    def render(self, world: int = 0) -> np.ndarray | None:
        """Draw one world (an RGB array in ``rgb_array`` mode)."""
        return self._renderer.draw(construction_frame(self.core, world))

    def close(self) -> None:
        """Close any render window."""
        self._renderer.close()


class ConstructionEnv(OneWorldParallelEnv):
    """The PettingZoo face: one world, dicts keyed by ``robot_i`` (see the module card)."""

    metadata = {"render_modes": ["human", "rgb_array"], "name": "construction_v0",
                "render_fps": 10, "is_parallelizable": True}

    def __init__(self, preset: str | ConstructionConfig = "level3",
                 morphology: int | str | Morphology = 3, render_mode: str | None = None,
                 **config: Any) -> None:
        batch = BatchedConstructionEnv(preset, 1, morphology, render_mode, **config)
        self.morphology = batch.morphology
        self.render_mode = render_mode
        self._setup(batch, spaces.Box(0.0, 1.0, (self.morphology.n_sensors,), np.float32),
                    spaces.Box(0.0, 1.0, (2,), np.float32))

    def _reset_core(self, world_seed: int, options: dict | None) -> np.ndarray:
        layout = (options or {}).get("layout")
        return self.core.reset([world_seed], None if layout is None else [layout])
