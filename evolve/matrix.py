"""A sweep's re-evaluation matrix: evolved-on × evaluated-on means, Holm-corrected Welch tests, verdicts.

Every finished cell of a sweep was re-evaluated on every morphology of the sweep, with the
``forward``, ``random`` and ``reactive`` baselines on the same layouts. ``matrix`` pools those
tables: ``matrix.csv`` (long: one row per task, evolved-on, evaluated-on and seed), and per
task the table of means, the tests of "own morphology against each other one", a verdict per
controller, a heat map and box plots. A baseline's row name is the baseline's.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from evolve.reevaluate import CHAMPION
from evolve.results import atomic_write, pyplot, save_figure
from evolve.statistics import ALPHA, finite_or_none, holm, learned, welch
from evolve.sweep import cells, load_spec

__all__ = ["MATRIX_COLUMNS", "lifetimes", "matrix"]

MATRIX_COLUMNS = ("task", "evolved_on", "evaluated_on", "seed", "mean", "sd", "n")
"""Columns of ``matrix.csv``; ``evolved_on`` is a morphology or a baseline's name."""


def lifetimes(sweep_dir: str | Path):
    """Every re-evaluation lifetime of every finished cell: a DataFrame with task, evolved_on
    (a morphology, or a baseline's name), evaluated_on, seed, lifetime, fitness.

    A baseline ran in each cell of a (task, seed) on the same layouts; its rows are kept
    once.
    """
    import pandas as pd

    frames = []
    for cell, path in sorted(cells(sweep_dir).items(), key=lambda kv: kv[0].name):
        t = pd.read_csv(path / "reevaluation.csv", dtype={"morphology": str})
        t = t.assign(task=cell.task, seed=cell.seed,
                     evolved_on=np.where(t.controller == CHAMPION, cell.morphology, t.controller))
        frames.append(t.rename(columns={"morphology": "evaluated_on"}))
    if not frames:
        raise ValueError(f"{sweep_dir} has no finished cell yet")
    table = pd.concat(frames, ignore_index=True)
    table = table.drop_duplicates(["task", "evolved_on", "evaluated_on", "seed", "lifetime"])
    return table[["task", "evolved_on", "evaluated_on", "seed", "lifetime", "fitness"]]


def _order(values, spec_order):
    return [v for v in spec_order if v in set(values)]


def matrix(sweep_dir: str | Path, alpha: float = ALPHA) -> dict:
    """Write the matrix files into the sweep directory and return what they say.

    Files: ``matrix.csv``; per task ``matrix-<task>.csv`` (means, evolved-on × evaluated-on),
    ``tests-<task>.csv`` (Welch own vs each other, with Holm-adjusted p over the task's
    family), ``heatmap-<task>.png``, ``boxplot-<task>.png``; ``matrix.json`` (per task: means,
    each controller's verdict, and whether it beat ``reactive`` on its own morphology).
    """
    sweep_dir = Path(sweep_dir)
    spec = load_spec(sweep_dir)
    table = lifetimes(sweep_dir)
    grouped = table.groupby(["task", "evolved_on", "evaluated_on", "seed"], sort=False)["fitness"]
    long = grouped.agg(mean="mean", sd=lambda x: float(np.std(x, ddof=1)) if len(x) > 1 else
                       float("nan"), n="count").reset_index()
    atomic_write(sweep_dir / "matrix.csv", long[list(MATRIX_COLUMNS)].to_csv(index=False))
    report: dict = {"tasks": {}}
    for task in _order(table.task, spec.tasks):
        sub = table[table.task == task]
        evaluated = _order(sub.evaluated_on, spec.morphologies)
        rows = _order(sub.evolved_on, spec.morphologies) + [
            b for b in dict.fromkeys(sub.evolved_on) if b not in spec.morphologies]
        means = (sub.groupby(["evolved_on", "evaluated_on"])["fitness"].mean().unstack()
                 .reindex(index=rows, columns=evaluated))
        atomic_write(sweep_dir / f"matrix-{task}.csv", means.to_csv())
        tests, verdicts = _tests(sub, rows, evaluated, spec.morphologies, alpha)
        atomic_write(sweep_dir / f"tests-{task}.csv", tests.to_csv(index=False))
        report["tasks"][task] = {
            "means": {r: {c: finite_or_none(means.loc[r, c]) for c in evaluated} for r in rows},
            "controllers": verdicts}
        _heatmap(means, task, sweep_dir / f"heatmap-{task}.png")
        _boxplot(sub, rows, evaluated, task, sweep_dir / f"boxplot-{task}.png")
    atomic_write(sweep_dir / "matrix.json", json.dumps(report, indent=2) + "\n")
    return report


def _tests(sub, rows, evaluated, morphologies, alpha: float):
    """Each evolved controller's own morphology against each other one (Holm over the task),
    its verdict, and whether it beat ``reactive`` where it was evolved."""
    import pandas as pd

    def fit(evolved_on, evaluated_on):
        s = sub[(sub.evolved_on == evolved_on) & (sub.evaluated_on == evaluated_on)]
        return s.fitness.to_numpy()

    records = []
    for r in rows:
        if r not in morphologies or r not in evaluated:
            continue
        own = fit(r, r)
        for c in evaluated:
            if c != r:
                w = welch(own, fit(r, c))
                records.append({"evolved_on": r, "evaluated_on": c, "own_mean": own.mean(),
                                "other_mean": fit(r, c).mean(), "t": w["t"], "p": w["p"]})
    tests = pd.DataFrame(records, columns=["evolved_on", "evaluated_on", "own_mean", "other_mean",
                                           "t", "p"])
    tests["p_holm"] = holm(tests.p.to_numpy()) if len(tests) else []
    verdicts = {}
    for r in rows:
        if r not in morphologies:
            continue
        own = fit(r, r)
        reactive = fit("reactive", r)
        beat = learned(own, reactive if len(reactive) else None, alpha) if len(own) else None
        mine = tests[tests.evolved_on == r]
        if beat is False:
            verdict = "no learning"
        elif beat is None or mine.empty or mine.p_holm.isna().all():
            verdict = "undetermined"
        else:
            worse = (mine.other_mean < mine.own_mean) & (mine.p_holm < alpha)
            verdict = "not robust" if worse.any() else "robust"
        vs = welch(own, reactive) if len(reactive) and len(own) else {"t": None, "p": None}
        verdicts[r] = {"verdict": verdict, "learned": beat, "vs_reactive": vs,
                       "worse_on": [] if mine.empty else
                       mine.evaluated_on[(mine.other_mean < mine.own_mean)
                                         & (mine.p_holm < alpha)].tolist()}
    return tests, verdicts


def _heatmap(means, task: str, path: Path) -> None:
    plt = pyplot()
    values = means.to_numpy(dtype=np.float64)
    fig, ax = plt.subplots(figsize=(1.1 * values.shape[1] + 2.5, 0.6 * values.shape[0] + 1.5))
    im = ax.imshow(values, cmap="viridis", aspect="auto")
    for i in range(values.shape[0]):
        for j in range(values.shape[1]):
            if not np.isnan(values[i, j]):
                colour = "black" if values[i, j] > np.nanmean(values) else "white"
                ax.text(j, i, f"{values[i, j]:.3f}", ha="center", va="center", color=colour,
                        fontsize=9)
    ax.set_xticks(range(values.shape[1]), means.columns)
    ax.set_yticks(range(values.shape[0]), means.index)
    ax.set_xlabel("evaluated on")
    ax.set_ylabel("evolved on (or baseline)")
    ax.set_title(f"{task}: mean fitness on new layouts")
    fig.colorbar(im, ax=ax)
    save_figure(fig, path)


def _boxplot(sub, rows, evaluated, task: str, path: Path) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(1, len(rows), figsize=(2.2 * len(rows) + 1, 3.5), sharey=True,
                             squeeze=False)
    for ax, r in zip(axes[0], rows, strict=True):
        data = [sub[(sub.evolved_on == r) & (sub.evaluated_on == c)].fitness.to_numpy()
                for c in evaluated]
        ax.boxplot(data)
        ax.set_xticks(range(1, len(evaluated) + 1), evaluated)
        ax.set_title(r if r not in evaluated else f"evolved on {r}", fontsize=9)
        ax.set_xlabel("evaluated on", fontsize=8)
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].set_ylabel("fitness")
    fig.suptitle(f"{task}: re-evaluation")
    save_figure(fig, path)
