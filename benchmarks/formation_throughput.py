"""Throughput of the formation env with its reference controllers: env step vs controller time.

Usage: python benchmarks/formation_throughput.py [--controllers all] [--robots 7,20,100]
       [--worlds 20] [--steps 200] [--seed 0]
Prints a table and one JSON line.
"""

from __future__ import annotations

import argparse
import json

from timing import time_control_loop

import swarmenv
from swarmenv.envs.formation.controllers import CONTROLLERS, formation_of, make_controller


def bench(name: str, robots: int, n_worlds: int, steps: int, seed: int) -> dict:
    """Mean wall time per step of the batched env and of the controller, from random starts
    (the first steps, while the swarm is still gathering, which is the costly part for chains)."""
    env = swarmenv.batched_env("formation", n_worlds=n_worlds, robots=robots,
                               formation=formation_of(name), lifetime=steps + 4)
    obs = env.reset(seed=seed)
    controller = make_controller(name, env.config)
    for _ in range(3):  # imports (scipy for the chain error) and first allocations
        obs, *_ = env.step(controller.act(obs))
    env_s, act_s = time_control_loop(env, controller, obs, steps)
    return {"controller": name, "robots": robots, "worlds": n_worlds, "env_ms": env_s * 1e3,
            "controller_ms": act_s * 1e3,
            "robot_steps_per_s": n_worlds * robots / (env_s + act_s)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--controllers", default="all", help="comma-separated names, or 'all'")
    p.add_argument("--robots", default="7,20,100")
    p.add_argument("--worlds", type=int, default=20)
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    names = CONTROLLERS if args.controllers == "all" else tuple(args.controllers.split(","))
    for name in names:
        if name not in CONTROLLERS:
            p.error(f"unknown controller {name!r}; valid: {', '.join(CONTROLLERS)}")
    rows = [bench(name, int(r), args.worlds, args.steps, args.seed)
            for r in args.robots.split(",") for name in names]
    print(f"formation, {args.worlds} worlds, {args.steps} steps from random starts")
    print(f"{'controller':>26} {'robots':>7} {'env step ms':>12} {'controller ms':>14} "
          f"{'robot-steps/s':>14}")
    for r in rows:
        print(f"{r['controller']:>26} {r['robots']:>7} {r['env_ms']:>12.2f} "
              f"{r['controller_ms']:>14.2f} {r['robot_steps_per_s']:>14,.0f}")
    print(json.dumps({"benchmark": "formation_throughput", "worlds": args.worlds,
                      "steps": args.steps, "rows": rows}))


if __name__ == "__main__":
    main()
