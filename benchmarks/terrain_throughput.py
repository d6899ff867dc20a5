"""Throughput of the three-task scenario: the terrain env step vs the SWARMORPH interpreter.

Usage: python benchmarks/terrain_throughput.py [--robots 4,100,1000] [--seconds 20] [--seed 0]
Each robot count runs on the arena the scenario uses for it (4: terrain-basic, more:
terrain-scalable), every robot running the library's ``three-task`` script. Prints a table
(with how much faster than real time the arena simulates, how much faster its physics
alone would: the floor, and how many times the physics a whole step costs, the physics timed
inside the run: a ratio that, unlike the times, hardly moves with a shared machine's hour) and
one JSON line. The scalability experiment's speed is
``--robots 1000 --seconds 1500``: the first seconds (the default 20) are nearly all
phototaxis, the cheapest part of a run.
"""

from __future__ import annotations

import argparse
import json
import time

from timing import time_control_loop

import swarmenv
from swarmenv.swarmorph import load_script
from swarmenv.swarmorph.interpreter import ScriptController
from swarmenv.terrain.scenario import ARENAS

PHYSICS_STEPS = 50
"""Steps of bare physics timed after the run, for the physics-only column."""


def _timed_physics(io) -> list[float]:
    """Time ``io.step`` (the physics of each env step) from now on; returns the running total
    in seconds, a one-element list. The physics as the run meets it, among its contacts and
    grips, taken in the same minutes as the step: what a step costs over it does not drift
    with the machine's hour as the times themselves do."""
    total = [0.0]
    step = io.step

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        step(*args, **kwargs)
        total[0] += time.perf_counter() - t0

    io.step = timed
    return total


def bench(robots: int, seconds: float, seed: int) -> dict:
    """Wall time per step of the env and of the interpreter over ``seconds`` simulated."""
    arena = "basic" if robots == 4 else "scalable"
    steps = max(1, round(seconds * 10))
    t0 = time.perf_counter()
    env = swarmenv.batched_env(ARENAS[arena], robots=robots, lifetime=steps)
    obs = env.reset(seed=seed)
    controller = ScriptController(env.config, load_script("three-task"), seed=seed)
    build = time.perf_counter() - t0
    core = env.core
    in_run = _timed_physics(core.io)
    env_s, act_s = time_control_loop(env, controller, obs, steps)
    del core.io.step  # the batch's own method again
    dt = env.config.dt
    pushed, fell = int(core.pushed[0].sum()), int(core.fallen[0].sum())
    # the floor: the physics of one step alone (its sub-steps), from where the run ended
    t0 = time.perf_counter()
    for _ in range(PHYSICS_STEPS):
        core.io.step(dt, env.config.substeps)
    physics_s = (time.perf_counter() - t0) / PHYSICS_STEPS
    return {"arena": arena, "robots": robots, "steps": steps, "build_s": build,
            "pushed": pushed, "objects": int(core.n_objects), "casualties": fell,
            "env_ms": env_s * 1e3, "interpreter_ms": act_s * 1e3, "physics_ms": physics_s * 1e3,
            "physics_real_time_factor": dt / physics_s,
            "physics_in_run_ms": in_run[0] / steps * 1e3,
            "step_over_physics_in_run": (env_s + act_s) * steps / in_run[0],
            "robot_steps_per_s": robots / (env_s + act_s),
            "interpreter_robot_steps_per_s": robots / act_s,
            "real_time_factor": dt / (env_s + act_s)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--robots", default="4,100,1000")
    p.add_argument("--seconds", type=float, default=20.0, help="simulated seconds each")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    try:
        counts = [int(n) for n in args.robots.split(",")]
    except ValueError:
        p.error(f"--robots must be whole numbers separated by commas, got {args.robots!r}")
    rows = [bench(n, args.seconds, args.seed) for n in counts]
    print(f"three-task scenario, {args.seconds:g} simulated seconds, seed {args.seed}")
    print(f"{'arena':>9} {'robots':>7} {'env step ms':>12} {'physics ms':>11} {'interpreter ms':>15} "
          f"{'robot-steps/s':>14} {'interp. only':>13} {'x real time':>12} {'physics only':>13} "
          f"{'step/physics':>13} {'pushed':>8} {'fell':>5}")
    for r in rows:
        print(f"{r['arena']:>9} {r['robots']:>7} {r['env_ms']:>12.2f} {r['physics_ms']:>11.2f} "
              f"{r['interpreter_ms']:>15.2f} {r['robot_steps_per_s']:>14,.0f} "
              f"{r['interpreter_robot_steps_per_s']:>13,.0f} {r['real_time_factor']:>12.1f} "
              f"{r['physics_real_time_factor']:>13.1f} {r['step_over_physics_in_run']:>13.2f} "
              f"{r['pushed']:>4}/{r['objects']:<3} "
              f"{r['casualties']:>5}")
    print(json.dumps({"benchmark": "terrain_throughput", "seconds": args.seconds, "rows": rows}))


if __name__ == "__main__":
    main()
