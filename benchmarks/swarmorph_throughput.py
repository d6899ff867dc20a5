"""Throughput of SWARMORPH trials: the assembly env step vs the script interpreter, in worlds at once.

Usage: python benchmarks/swarmorph_throughput.py [--cases line:6:2,lines-of-three:12:3]
       [--worlds 1,8] [--seconds 120] [--seed 0]
A case is SCRIPT:ROBOTS:ARENA (metres). Prints a table and one JSON line.
"""

from __future__ import annotations

import argparse
import json

from timing import time_control_loop

import swarmenv
from swarmenv.swarmorph.interpreter import ScriptController
from swarmenv.swarmorph.trial import team_scripts


def bench(script: str, robots: int, arena: float, n_worlds: int, seconds: float, seed: int) -> dict:
    """Wall time per step of the env and of the interpreter over ``seconds`` simulated."""
    scripts = team_scripts(script, robots)
    steps = max(1, round(seconds * 10))
    env = swarmenv.batched_env("assembly", n_worlds=n_worlds, robots=robots, arena=arena,
                               lifetime=steps)
    obs = env.reset(seed=seed)
    controller = ScriptController(env.config, scripts, seed=seed)
    env_s, act_s = time_control_loop(env, controller, obs, steps)
    return {"script": script, "robots": robots, "arena": arena, "worlds": n_worlds,
            "env_ms": env_s * 1e3, "interpreter_ms": act_s * 1e3,
            "robot_steps_per_s": n_worlds * robots / (env_s + act_s)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", default="line:6:2,lines-of-three:12:3")
    p.add_argument("--worlds", default="1,8")
    p.add_argument("--seconds", type=float, default=120.0)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    cases = []
    for case in args.cases.split(","):
        try:
            script, robots, arena = case.split(":")
            cases.append((script, int(robots), float(arena)))
        except ValueError:
            p.error(f"bad case {case!r}: write SCRIPT:ROBOTS:ARENA, e.g. line:6:2")
    rows = [bench(s, r, a, int(w), args.seconds, args.seed)
            for s, r, a in cases for w in args.worlds.split(",")]
    print(f"SWARMORPH trials, {args.seconds:g} simulated seconds, seed {args.seed}")
    print(f"{'script':>22} {'robots':>7} {'worlds':>7} {'env step ms':>12} {'interpreter ms':>15} "
          f"{'robot-steps/s':>14}")
    for r in rows:
        print(f"{r['script']:>22} {r['robots']:>7} {r['worlds']:>7} {r['env_ms']:>12.2f} "
              f"{r['interpreter_ms']:>15.2f} {r['robot_steps_per_s']:>14,.0f}")
    print(json.dumps({"benchmark": "swarmorph_throughput", "seconds": args.seconds, "rows": rows}))


if __name__ == "__main__":
    main()
