"""One morphology-growth trial: robots run SWARMORPH scripts in the assembly env until time runs out."""

from __future__ import annotations

import math
from dataclasses import dataclass

import swarmenv
from swarmenv.sim.render import save_video
from swarmenv.swarmorph.interpreter import ScriptController
from swarmenv.swarmorph.library import load_script
from swarmenv.swarmorph.program import Program
from swarmenv.swarmorph.shape import Shape, copies

__all__ = ["MASTER_ONLY", "Trial", "run_trial", "team_scripts"]

MASTER_ONLY = ("triangle-replicator", "step-replicator", "line-replicator")
"""Library scripts only robot 0 starts with; the others run ``receive-and-execute``."""


def team_scripts(script: str, robots: int) -> Program | list[Program]:
    """What a team of ``robots`` runs for a script (a library name or a file): the script for
    all, or for a :data:`MASTER_ONLY` one, the script for robot 0 and ``receive-and-execute``
    for the rest."""
    program = load_script(script)
    if script not in MASTER_ONLY:
        return program
    return [program] + [load_script("receive-and-execute")] * (robots - 1)


@dataclass(frozen=True)
class Trial:
    """What one trial built."""

    formed: bool
    """Whether the target shape stood at some check (every second)."""
    seconds: float | None
    """When it first did."""
    copies: int
    """Entities equal to the target at the end."""
    graph: list[list]
    """The connections at the end: ``[gripping_robot, gripped_robot, slot]``."""
    bad_frames: int = 0
    """Received frames that decoded to no script, dropped by their receivers."""


def run_trial(scripts: Program | list[Program], robots: int, target: Shape | None, seed: int = 0,
              seconds: float = 600.0, render: str | None = None, until_copies: int = 0,
              **config) -> Trial:
    """Run ``scripts`` (one for all, or one per robot) for ``seconds``; checks the graph
    against ``target`` once a simulated second. ``until_copies`` ends the trial at the first
    check that many copies of the target stand (``copies`` and ``graph`` are then those of
    that moment); 0 runs it the whole time."""
    if isinstance(robots, bool) or not isinstance(robots, int) or robots < 1:
        raise ValueError(f"robots must be a whole number, at least 1; got {robots!r}")
    if isinstance(seconds, bool) or not isinstance(seconds, int | float) or not (
            math.isfinite(seconds) and seconds > 0):
        raise ValueError(f"seconds must be a positive, finite number; got {seconds!r}")
    env = swarmenv.batched_env("assembly", robots=robots, lifetime=max(1, round(seconds * 10)),
                               render_mode="rgb_array" if render else None, **config)
    obs = env.reset(seed=seed)
    controller = ScriptController(env.config, scripts, seed=seed)
    per_second = max(1, round(1.0 / env.config.dt))
    frames = [env.render()] if render else []
    formed_at = None
    for t in range(env.config.lifetime):
        obs, *_ = env.step(controller.act(obs))
        if (t + 1) % per_second == 0:
            if render:
                frames.append(env.render())
            if target is None or (formed_at is not None and not until_copies):
                continue
            standing = copies(env.core.graph(), target)
            if formed_at is None and standing >= 1:
                formed_at = (t + 1) * env.config.dt
            if until_copies and standing >= until_copies:
                break
    if render:
        save_video(frames, render, fps=10)
    graph = env.core.graph()
    return Trial(formed_at is not None, formed_at, copies(graph, target) if target is not None else 0, graph,
                 int(controller.infos()["bad_frames"][0]))
