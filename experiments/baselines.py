"""Mean fitness of the baseline controllers on every construction level (the bar evolution must clear).

Usage: python experiments/baselines.py [--lifetimes 20] [--morphology 3] [--seed 2026]
Prints a table and one JSON line.
"""

from __future__ import annotations

import argparse
import json

from tqdm import tqdm

import swarmenv
from swarmenv.controllers import BASELINES, make_baseline, run_lifetimes

# the minimal-sensor preset is meant for its sector morphologies
TASKS = {"level1": None, "level2": None, "level3": None, "watson": "sectors-3-r20"}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--lifetimes", type=int, default=20)
    p.add_argument("--morphology", default="3")
    p.add_argument("--steps", type=int, default=None, help="default: each task's lifetime")
    p.add_argument("--seed", type=int, default=2026)
    args = p.parse_args()
    rows = []
    jobs = [(t, b) for t in TASKS for b in BASELINES]
    for task, name in tqdm(jobs, desc="baselines"):
        morph = TASKS[task] or args.morphology
        env = swarmenv.batched_env(f"construction-{task}", n_worlds=args.lifetimes, morphology=morph)
        res = run_lifetimes(env, make_baseline(name, env.morphology, seed=args.seed), seed=args.seed,
                            steps=args.steps)
        rows.append({"task": task, "morphology": env.morphology.name, "controller": name,
                     "steps": args.steps or env.config.lifetime, "lifetimes": args.lifetimes,
                     "mean_fitness": float(res.fitness.mean()), "std_fitness": float(res.fitness.std()),
                     "mean_counts": [float(c) for c in res.counts.mean(axis=0)]})
    print(f"{'task':<8} {'morph':<14} {'controller':<9} {'mean':>7} {'std':>7}  mean n_A/n_B/n_C")
    for r in rows:
        a, b, c = r["mean_counts"]
        print(f"{r['task']:<8} {r['morphology']:<14} {r['controller']:<9} {r['mean_fitness']:>7.4f} "
              f"{r['std_fitness']:>7.4f}  {a:.2f}/{b:.2f}/{c:.2f}")
    print(json.dumps({"experiment": "baselines", "seed": args.seed, "rows": rows}))


if __name__ == "__main__":
    main()
