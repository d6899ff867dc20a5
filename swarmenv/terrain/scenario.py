"""One run of the three-task scenario: every robot runs the ``three-task`` script on a terrain env."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import swarmenv
from swarmenv.sim.render import save_video
from swarmenv.swarmorph.interpreter import ScriptController
from swarmenv.swarmorph.library import load_script
from swarmenv.swarmorph.on_terrain import TerrainBehaviour
from swarmenv.swarmorph.program import Program

__all__ = ["ARENAS", "Scenario", "run_scenario"]

ARENAS = {"basic": "terrain-basic", "scalable": "terrain-scalable"}
"""Arena names and their env ids."""


@dataclass(frozen=True)
class Scenario:
    """What one run achieved."""

    pushed: int
    """Objects pushed 30 cm toward the light, across the band."""
    times: list[float]
    """When each of them counted as pushed (s), earliest first."""
    casualties: int
    """Robots that fell."""
    robots: int
    """Robots in the arena."""
    seconds: float
    """Simulated time (s): the limit, or less when every object was pushed or every robot fell."""
    objects: int
    """Objects in the arena."""


def run_scenario(robots: int = 4, arena: str = "basic", seed: int = 0, seconds: float = 6000.0,
                 render: str | None = None, frame_every: float = 5.0, script: Program | None = None,
                 behaviour: TerrainBehaviour | None = None, **config) -> Scenario:
    """Run ``script`` (the library's ``three-task`` by default) on every robot for ``seconds``
    simulated seconds, or until every object is pushed or every robot has fallen. ``render``
    names a GIF (or MP4) of ``rgb_array`` frames, one each ``frame_every`` simulated seconds."""
    if arena not in ARENAS:
        raise ValueError(f"unknown arena {arena!r}; valid: {', '.join(ARENAS)}")
    if isinstance(robots, bool) or not isinstance(robots, int) or robots < 1:
        raise ValueError(f"robots must be a whole number, at least 1; got {robots!r}")
    if isinstance(seconds, bool) or not isinstance(seconds, int | float) or not (
            math.isfinite(seconds) and seconds >= 0):
        raise ValueError(f"seconds must be a non-negative, finite number; got {seconds!r}")
    if not (math.isfinite(frame_every) and frame_every > 0):
        raise ValueError(f"frame_every must be a positive number of seconds; got {frame_every!r}")
    steps = round(seconds * 10)
    env = swarmenv.batched_env(ARENAS[arena], robots=robots, lifetime=max(1, steps),
                               render_mode="rgb_array" if render else None, **config)
    obs = env.reset(seed=seed)
    controller = ScriptController(env.config, script or load_script("three-task"), seed=seed,
                                  behaviour=behaviour)
    every = max(1, round(frame_every / env.config.dt))
    frames = [env.render()] if render else []
    core = env.core
    t = 0
    while t < steps and not core.pushed.all() and not core.fallen.all():
        obs, *_ = env.step(controller.act(obs))
        t += 1
        if render and t % every == 0:
            frames.append(env.render())
    if render:
        if not t % every == 0 or t == 0:
            frames.append(env.render())
        save_video(frames, render, fps=10)
    at = core.pushed_at[0]
    times = sorted(float(x) for x in at[np.isfinite(at)])
    return Scenario(int(core.pushed[0].sum()), [round(x, 1) for x in times], int(core.fallen[0].sum()),
                    robots, round(t * env.config.dt, 1), int(core.n_objects))
