"""The minimal-sensor study (Watson & Nitschke): sensor count × range, a two-way ANOVA with interaction.

Its runs are a sweep over the ``sectors-N-rR`` morphologies (``python -m evolve sweep --tasks
watson --morphologies sectors-3-r20,sectors-3-r50,...``). Each run contributes one value, its
champion's mean fitness on new layouts with its own sensors (from the cell's re-evaluation),
and its best training fitness is kept beside it as the papers reported that.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from evolve.reevaluate import CHAMPION
from evolve.results import atomic_write, pyplot, read_stats, save_figure
from evolve.statistics import finite_or_none
from evolve.sweep import cells

__all__ = ["anova", "runs"]

_SECTORS = re.compile(r"^sectors-(\d+)-r(\d+(?:\.\d+)?)$")


def runs(sweep_dir: str | Path):
    """One row per finished cell: task, morphology, sensors, range, seed, fitness (champion on
    new layouts, own morphology), best_fitness (best training fitness of the run)."""
    import pandas as pd

    rows = []
    for cell, path in sorted(cells(sweep_dir).items(), key=lambda kv: kv[0].name):
        match = _SECTORS.match(cell.morphology)
        if not match:
            raise ValueError(f"cell {cell.name}: the minimal-sensor study needs sectors-N-rR "
                             f"morphologies, got {cell.morphology!r}")
        table = pd.read_csv(path / "reevaluation.csv", dtype={"morphology": str})
        own = table[(table.controller == CHAMPION) & (table.morphology == cell.morphology)]
        rows.append({"task": cell.task, "morphology": cell.morphology,
                     "sensors": int(match.group(1)), "range": float(match.group(2)),
                     "seed": cell.seed, "fitness": float(own.fitness.mean()),
                     "best_fitness": float(read_stats(path / "stats.csv").best_fitness.max())})
    if not rows:
        raise ValueError(f"{sweep_dir} has no finished cell yet")
    return pd.DataFrame(rows)


def anova(sweep_dir: str | Path, response: str = "fitness") -> dict:
    """Two-way ANOVA (type II) of ``response`` on sensor count × range with interaction, per
    task; writes ``minimal.csv``, ``anova-<task>.csv``, ``minimal-<task>.png`` (box plots) and
    ``minimal.json`` (F and p per term, means per cell, the best sensor count)."""
    try:
        import statsmodels.api as sm
        from statsmodels.formula.api import ols
    except ImportError as exc:
        raise RuntimeError("the ANOVA needs statsmodels: pip install 'swarmenv[experiments]'") from exc

    sweep_dir = Path(sweep_dir)
    table = runs(sweep_dir)
    atomic_write(sweep_dir / "minimal.csv", table.to_csv(index=False))
    report: dict = {"response": response, "tasks": {}}
    for task, sub in table.groupby("task", sort=False):
        info: dict = {"runs": len(sub),
                      "means": {m: float(v) for m, v in
                                sub.groupby("morphology")[response].mean().items()}}
        by_count = sub.groupby("sensors")[response].mean()
        info["best_sensor_count"] = int(by_count.idxmax())
        levels = sub.sensors.nunique(), sub["range"].nunique()
        if min(levels) >= 2 and len(sub) > levels[0] * levels[1]:
            model = ols(f"{response} ~ C(sensors) * C(range)", data=sub).fit()
            aov = sm.stats.anova_lm(model, typ=2)
            atomic_write(sweep_dir / f"anova-{task}.csv", aov.to_csv())
            info["anova"] = {term.replace("C(", "").replace(")", ""):
                             {"F": finite_or_none(aov.loc[term, "F"]),
                              "p": finite_or_none(aov.loc[term, "PR(>F)"]),
                              "df": float(aov.loc[term, "df"])}
                             for term in aov.index if term != "Residual"}
        else:
            info["anova"] = None  # needs two levels of each factor and replicates
        report["tasks"][task] = info
        _boxplot(sub, response, task, sweep_dir / f"minimal-{task}.png")
    atomic_write(sweep_dir / "minimal.json", json.dumps(report, indent=2) + "\n")
    return report


def _boxplot(sub, response: str, task: str, path: Path) -> None:
    plt = pyplot()
    names = sorted(sub.morphology.unique(), key=lambda m: (int(_SECTORS.match(m).group(1)),
                                                           float(_SECTORS.match(m).group(2))))
    fig, ax = plt.subplots(figsize=(1.2 * len(names) + 2, 3.5))
    ax.boxplot([sub[sub.morphology == m][response].to_numpy() for m in names])
    ax.set_xticks(range(1, len(names) + 1), names, rotation=30, ha="right")
    ax.set_ylabel(response.replace("_", " "))
    ax.set_title(f"{task}: sensor count × range")
    ax.grid(axis="y", alpha=0.3)
    save_figure(fig, path)
