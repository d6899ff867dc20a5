"""A short construction demo: run a baseline controller for one lifetime and save a GIF.

Usage: python -m swarmenv.demo [--task level3] [--morphology 3] [--controller reactive]
       [--steps 400] [--seed 0] [--out runs/demo.gif]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from tqdm import tqdm

import swarmenv
from swarmenv.controllers import BASELINES, make_baseline
from swarmenv.sim.render import save_video


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m swarmenv.demo", description=__doc__.splitlines()[0])
    p.add_argument("--task", default="level3", help="level1, level2, level3 or watson")
    p.add_argument("--morphology", default="3", help="1-5 or a name such as sectors-3-r20")
    p.add_argument("--controller", default="reactive", choices=BASELINES)
    p.add_argument("--steps", type=int, default=400, help="steps to run (at most the lifetime)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--every", type=int, default=4, help="keep every n-th frame")
    p.add_argument("--out", default="runs/demo.gif", help="a .gif or .mp4 file")
    args = p.parse_args(argv)
    try:
        env = swarmenv.batched_env(f"construction-{args.task}", n_worlds=1,
                                   morphology=args.morphology, render_mode="rgb_array")
        controller = make_baseline(args.controller, env.morphology, seed=args.seed)
    except (ValueError, TypeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    obs = env.reset(seed=args.seed)
    frames = [env.render()]
    steps = min(args.steps, env.config.lifetime)
    for t in tqdm(range(steps), desc=f"{args.task} / m{args.morphology}", unit="step"):
        obs, *_ = env.step(controller.act(obs))
        if (t + 1) % args.every == 0:
            frames.append(env.render())
    path = save_video(frames, args.out, fps=max(1, 10 // args.every) * 3)
    n = env.counts()[0]
    print(f"fitness {env.fitness()[0]:.3f}  (A {n[0]}, B {n[1]}, C {n[2]} in zones)  -> {path}")
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    raise SystemExit(main())
