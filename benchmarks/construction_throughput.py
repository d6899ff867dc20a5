"""Throughput of the construction env: full batched steps vs bare pymunk stepping vs the PettingZoo face.

Usage: python benchmarks/construction_throughput.py [--task level3] [--morphology 1]
       [--worlds 1,50,750] [--steps 50] [--threads 1,2]
Prints a table and one JSON line. ``--threads`` steps the physics in that many thread groups
(``batched_env(..., threads=N)``); each world count is measured at each thread count.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import swarmenv


def _time(fn, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n


def bench_batched(task: str, morphology: str, n_worlds: int, steps: int, seed: int,
                  threads: int = 1) -> dict:
    env = swarmenv.batched_env(f"construction-{task}", n_worlds=n_worlds, morphology=morphology,
                               threads=threads)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    shape = (n_worlds, env.n_robots, 2)
    for _ in range(3):  # JIT warm-up and first contacts
        env.step(rng.random(shape))
    io, cfg = env.core.io, env.config
    env_s = bare_s = 0.0
    # alternate short rounds so both timings see the same evolving worlds
    for _ in range(max(1, steps // 5)):
        acts = [rng.random(shape) for _ in range(5)]
        t0 = time.perf_counter()
        for a in acts:
            env.step(a)
        t1 = time.perf_counter()
        for _ in range(5):
            io.step(cfg.dt, cfg.substeps)  # bare physics: the robots keep their last drive
        t2 = time.perf_counter()
        env_s += t1 - t0
        bare_s += t2 - t1
    n = 5 * max(1, steps // 5)
    env_s, bare_s = env_s / n, bare_s / n
    robot_steps = n_worlds * env.n_robots
    return {"worlds": n_worlds, "threads": threads, "env_ms": env_s * 1e3, "bare_ms": bare_s * 1e3,
            "ratio": env_s / bare_s, "robot_steps_per_s": robot_steps / env_s}


def bench_parallel(task: str, morphology: str, steps: int, seed: int) -> dict:
    env = swarmenv.parallel_env(f"construction-{task}", morphology=morphology)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    acts = [{a: rng.random(2) for a in env.possible_agents} for _ in range(steps + 3)]
    for a in acts[:3]:
        env.step(a)
    it = iter(acts[3:])
    s = _time(lambda: env.step(next(it)), steps)
    return {"step_ms": s * 1e3, "robot_steps_per_s": env.config.n_robots / s}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="level3")
    p.add_argument("--morphology", default="1")
    p.add_argument("--worlds", default="1,50,750")
    p.add_argument("--steps", type=int, default=50)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", default="1", help="comma-separated thread counts")
    args = p.parse_args()
    rows = [bench_batched(args.task, args.morphology, int(b), args.steps, args.seed, int(t))
            for b in args.worlds.split(",") for t in args.threads.split(",")]
    pz = bench_parallel(args.task, args.morphology, max(args.steps, 200), args.seed)
    print(f"construction-{args.task}, morphology {args.morphology}, "
          f"{swarmenv.batched_env(f'construction-{args.task}').n_robots} robots")
    print(f"{'worlds':>7} {'threads':>7} {'env step ms':>12} {'bare physics ms':>16} {'env/bare':>9} "
          f"{'robot-steps/s':>14} {'vs PettingZoo':>14}")
    for r in rows:
        r["speedup_vs_parallel"] = r["robot_steps_per_s"] / pz["robot_steps_per_s"]
        print(f"{r['worlds']:>7} {r['threads']:>7} {r['env_ms']:>12.2f} {r['bare_ms']:>16.2f} "
              f"{r['ratio']:>9.2f} {r['robot_steps_per_s']:>14.0f} {r['speedup_vs_parallel']:>13.1f}x")
    print(f"PettingZoo face, one world: {pz['step_ms']:.3f} ms a step, "
          f"{pz['robot_steps_per_s']:.0f} robot-steps/s")
    print(json.dumps({"benchmark": "construction_throughput", "task": args.task,
                      "morphology": args.morphology, "batched": rows, "parallel": pz}))


if __name__ == "__main__":
    main()
