"""The "does it learn" table: re-evaluated champions beside the baselines on the same layouts; the mean trend.

Usage: python experiments/learning_table.py RUN_DIR [RUN_DIR ...]
Each run must have been re-evaluated on its own morphology (``python -m evolve reevaluate RUN
--morphologies M --lifetimes 20``). Prints a Markdown table and one JSON line.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from evolve.loop import load_run
from evolve.statistics import welch


def row(path: Path) -> dict:
    """One run's figures."""
    run = load_run(path)
    table = pd.read_csv(path / "reevaluation.csv", dtype={"morphology": str})
    own = table[table.morphology == run.config.morphology]
    fit = {c: g.fitness.to_numpy() for c, g in own.groupby("controller")}
    mean = run.stats.mean_fitness.to_numpy()
    k = max(1, min(3, len(mean) // 3))
    rho = stats.spearmanr(np.arange(len(mean)), mean).statistic if len(mean) > 2 else np.nan
    champion = json.loads((path / "champion.json").read_text())
    return {"task": run.config.task, "morphology": run.config.morphology,
            "generations": len(mean), "champion_generation": champion.get("generation"),
            "champion": float(fit["champion"].mean()),
            "champion_sd": float(fit["champion"].std(ddof=1)),
            "lifetimes": len(fit["champion"]),
            **{b: float(fit[b].mean()) for b in ("reactive", "forward", "random") if b in fit},
            "p_vs_reactive": welch(fit["champion"], fit["reactive"])["p"],
            "mean_first": float(mean[:k].mean()), "mean_last": float(mean[-k:].mean()),
            "mean_trend_rho": float(rho)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+")
    args = p.parse_args(argv)
    rows = [row(Path(r)) for r in args.runs]
    print("| task | morphology | generations | champion from generation | champion (mean ± sd) | "
          "`reactive` | `forward` | `random` | Welch p vs `reactive` | population mean, first → "
          "last 3 generations | Spearman ρ (mean vs generation) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(f"| {r['task']} | {r['morphology']} | {r['generations']} | "
              f"{r['champion_generation']} | {r['champion']:.3f} ± {r['champion_sd']:.3f} | "
              f"{r.get('reactive', float('nan')):.3f} | {r.get('forward', float('nan')):.3f} | "
              f"{r.get('random', float('nan')):.3f} | {r['p_vs_reactive']:.2g} | "
              f"{r['mean_first']:.3f} → {r['mean_last']:.3f} | {r['mean_trend_rho']:.2f} |")
    print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
