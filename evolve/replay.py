"""Replay: render one lifetime of a run's champion to a GIF or MP4."""

from __future__ import annotations

from pathlib import Path

from tqdm.auto import tqdm

import swarmenv
from evolve.evaluation import champion_flags, env_morphology
from hyperneat.cppn import TorchCPPN
from hyperneat.network import SubstrateController
from hyperneat.substrate import Substrate
from swarmenv.morphologies import get
from swarmenv.sim.render import save_video

__all__ = ["replay"]


def replay(run, morphology: str | int | None = None, out: str | Path | None = None,
           seed: int = 0, steps: int | None = None, every: int = 5, progress: bool = True) -> Path:
    """Render one lifetime of the champion (on ``morphology``, default the evolved one)."""
    from evolve.loop import load_run

    if not hasattr(run, "champion"):
        run = load_run(run)
    if run.champion is None:
        raise ValueError(f"{run.path} has no champion yet (no generation has finished)")
    cfg = run.config
    name = get(str(morphology if morphology is not None else cfg.morphology)).name
    m = env_morphology(name)
    steps = steps or cfg.steps
    out = Path(out) if out is not None else Path(run.path) / f"replay-m{name}.gif"
    env = swarmenv.batched_env(f"construction-{cfg.task}", n_worlds=1, morphology=m,
                               n_robots=cfg.robots, lifetime=steps, render_mode="rgb_array")
    weights = Substrate(m, cfg.threshold, cfg.max_weight).weights(
        [TorchCPPN(run.champion, run.neat_config)])
    controller = SubstrateController(weights, [0], champion_flags(run.champion, name))
    obs = env.reset(seed=[seed])
    frames = [env.render()]
    for t in tqdm(range(steps), desc=f"replay m{name}", unit="step", disable=not progress):
        obs, *_ = env.step(controller.act(obs))
        if (t + 1) % every == 0:
            frames.append(env.render())
    return save_video(frames, out, fps=max(1, round(10 / every)) * 2)
