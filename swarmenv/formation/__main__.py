"""``python -m swarmenv.formation run CONTROLLER --robots N [--seed S] [--steps K] [--render F] [--json]``."""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

import swarmenv
from swarmenv.envs.formation.controllers import CONTROLLERS, formation_of, make_controller
from swarmenv.sim.render import save_video


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m swarmenv.formation",
                                description="Run a reference formation controller once.")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run one episode and report the formation metrics")
    r.add_argument("controller", help=", ".join(CONTROLLERS))
    r.add_argument("--robots", type=int, default=7)
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--steps", type=int, default=1500)
    r.add_argument("--render", default=None, metavar="FILE", help="a .gif or .mp4 file")
    r.add_argument("--json", action="store_true", help="one JSON line instead of a table")
    args = p.parse_args(argv)
    try:
        formation = formation_of(args.controller)
        env = swarmenv.batched_env("formation", robots=args.robots, formation=formation,
                                   lifetime=args.steps,
                                   render_mode="rgb_array" if args.render else None)
        controller = make_controller(args.controller, env.config)
    except (ValueError, TypeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    obs = env.reset(seed=args.seed)
    frames = [env.render()] if args.render else []
    info = env.core.metrics()
    for t in range(args.steps):
        obs, _, _, _, info = env.step(controller.act(obs))
        if args.render and (t + 1) % 5 == 0:
            frames.append(env.render())
    if args.render:
        save_video(frames, args.render, fps=20)
    result = {k: (np.asarray(v)[0].item()) for k, v in info.items()}
    result.update(controller=args.controller, robots=args.robots, seed=args.seed,
                  reached=bool(info["formed_at"][0] >= 0))
    if args.json:
        print(json.dumps(result))
    else:
        for k, v in result.items():
            print(f"{k:>14}: {v}")
    return 0 if result["reached"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
