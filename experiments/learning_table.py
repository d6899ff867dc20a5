"""The "does it learn" table: re-evaluated champions beside the baselines on the same layouts; the mean trend.

Usage: python experiments/learning_table.py RUN_DIR [RUN_DIR ...] [--plot FILE.png]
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


def plot(paths: list[Path], rows: list[dict], out: Path) -> None:
    """Left: champion and baselines per run (mean ± sd on the same layouts); right: each run's
    population-mean curve."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (bars, curves) = plt.subplots(1, 2, figsize=(12, 4))
    x = np.arange(len(rows))
    names = [f"{r['task']}\nm{r['morphology']}" for r in rows]
    bars.bar(x - 0.27, [r["champion"] for r in rows], 0.27, yerr=[r["champion_sd"] for r in rows],
             capsize=3, color="tab:red", label="champion")
    bars.bar(x, [r.get("reactive", np.nan) for r in rows], 0.27, color="0.45", label="reactive")
    bars.bar(x + 0.27, [r.get("forward", np.nan) for r in rows], 0.27, color="0.75",
             label="forward")
    for i, r in enumerate(rows):
        bars.text(i, r["champion"] + r["champion_sd"] + 0.01, f"p={r['p_vs_reactive']:.2g}",
                  ha="center", fontsize=8)
    bars.set_xticks(x, names)
    bars.set_ylabel("fitness on 20 new layouts")
    bars.legend(fontsize=8)
    bars.grid(axis="y", alpha=0.3)
    for path, r in zip(paths, rows, strict=True):
        curves.plot(load_run(path).stats.mean_fitness, label=f"{r['task']} m{r['morphology']}")
    curves.set_xlabel("generation")
    curves.set_ylabel("population mean fitness")
    curves.legend(fontsize=8)
    curves.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=80)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+")
    p.add_argument("--plot", default=None, help="also draw the figure into this PNG")
    args = p.parse_args(argv)
    rows = [row(Path(r)) for r in args.runs]
    if args.plot:
        plot([Path(r) for r in args.runs], rows, Path(args.plot))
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
