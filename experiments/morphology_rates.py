"""How often the library's SWARMORPH scripts form their morphology in seeded trials.

Usage: python experiments/morphology_rates.py [--trials 20] [--replicator-trials 5]
       [--workers 0] [--only line,shovel]
The rule-based scripts run as the slow tests run them (line 6 robots 600 s, horseshoe 8 600 s,
shovel 10 600 s, square 11 900 s; seeds 0..trials-1); the replicators with 12 robots for
900 s, counting trials with two copies too. Prints a table and one JSON line.
"""

from __future__ import annotations

import argparse
import json
import os
from concurrent.futures import ProcessPoolExecutor

from swarmenv.swarmorph import script_target
from swarmenv.swarmorph.trial import run_trial, team_scripts

RULE_BASED = [("line", 6, 600, None), ("horseshoe", 8, 600, None), ("shovel", 10, 600, None),
              ("square", 11, 900, None)]
"""Script, robots, time limit (s) and arena side (m; None: the env's) of each rule-based case."""
REPLICATORS = [("lines-of-three", 12, 900, 3.0), ("mini-squares", 12, 900, 3.0),
               ("triangle-replicator", 12, 900, 4.0)]
"""The same for the replicators."""


def trial(case: tuple[str, int, int, float | None], seed: int) -> tuple[str, int, bool, int, float]:
    """One seeded trial: (script, seed, formed, copies, seconds)."""
    name, robots, seconds, arena = case
    extra = {} if arena is None else {"arena": arena}
    t = run_trial(team_scripts(name, robots), robots, script_target(name), seed=seed,
                  seconds=seconds, **extra)
    return name, seed, bool(t.formed), int(t.copies), float(t.seconds)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=20, help="seeded trials of each rule-based script")
    p.add_argument("--replicator-trials", type=int, default=5)
    p.add_argument("--workers", type=int, default=0, help="processes (0: one per core)")
    p.add_argument("--only", default=None, help="comma-separated script names")
    args = p.parse_args()
    cases = [(c, args.trials) for c in RULE_BASED] + [(c, args.replicator_trials) for c in REPLICATORS]
    if args.only:
        wanted = set(args.only.split(","))
        unknown = wanted - {c[0] for c, _ in cases}
        if unknown:
            p.error(f"unknown script(s) {', '.join(sorted(unknown))}; valid: "
                    f"{', '.join(c[0] for c, _ in cases)}")
        cases = [(c, n) for c, n in cases if c[0] in wanted]
    jobs = [(c, s) for c, n in cases for s in range(n)]
    with ProcessPoolExecutor(args.workers or os.cpu_count() or 1) as pool:
        results = list(pool.map(trial, *zip(*jobs, strict=True)))
    rows = []
    print(f"{'script':>20} {'robots':>7} {'trials':>7} {'formed':>7} {'2 copies':>9} {'mean s':>8}")
    for (name, robots, _, _), n in cases:
        mine = [r for r in results if r[0] == name]
        formed = [r for r in mine if r[2]]
        two = sum(r[3] >= 2 for r in mine)
        mean = sum(r[4] for r in formed) / len(formed) if formed else float("nan")
        rows.append({"script": name, "robots": robots, "trials": n, "formed": len(formed),
                     "two_copies": two, "mean_seconds": mean})
        print(f"{name:>20} {robots:>7} {n:>7} {len(formed):>7} {two:>9} {mean:>8.1f}")
    print(json.dumps({"experiment": "morphology_rates", "rows": rows}))


if __name__ == "__main__":
    main()
