"""Re-evaluation across morphologies: the champion, unchanged, on every morphology's substrate."""

from __future__ import annotations

import io
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from evolve.evaluation import Evaluator, champion_flags, generation_seeds
from evolve.results import atomic_write
from swarmenv.morphologies import get

__all__ = ["REEVALUATION_STREAM", "reevaluate", "welch"]

REEVALUATION_STREAM = 1_000_000
"""Re-evaluation layouts come from this 'generation' of the run's seed: new, never evolved on."""


def welch(own: np.ndarray, others: np.ndarray) -> dict[str, float]:
    """Two-sided Welch t-test of own-morphology against re-evaluated fitness."""
    from scipy import stats

    if len(own) < 2 or len(others) < 2 or (np.ptp(own) == 0 and np.ptp(others) == 0):
        return {"t": float("nan"), "p": float("nan")}
    t, p = stats.ttest_ind(own, others, equal_var=False)
    return {"t": float(t), "p": float(p)}


def reevaluate(run, morphologies: Sequence[str | int] = ("1", "2", "3", "4", "5"),
               lifetimes: int = 20, steps: int | None = None, workers: int | None = None,
               write: bool = True):
    """Run the champion of ``run`` (a :class:`evolve.Run` or its directory) on each morphology.

    Every morphology sees the same ``lifetimes`` new layouts. Returns a DataFrame with
    columns morphology, lifetime, fitness, n_A, n_B, n_C; with ``write`` also saves
    ``reevaluation.csv``, ``reevaluation.png`` and ``reevaluation.json`` (means, stds and
    the Welch t-test of own morphology against the others) in the run directory.
    """
    import pandas as pd

    from evolve.loop import load_run

    if not hasattr(run, "champion"):
        run = load_run(run)
    if run.champion is None:
        raise ValueError(f"{run.path} has no champion yet (no generation has finished)")
    cfg = run.config
    names = [get(str(m)).name for m in morphologies]
    steps = steps or cfg.steps
    seeds = generation_seeds(cfg.seed, REEVALUATION_STREAM, lifetimes)
    frames = []
    for name in names:
        with Evaluator(cfg.task, name, cfg.robots, steps, workers or cfg.n_workers, cfg.backend,
                       cfg.threshold, cfg.max_weight) as ev:
            w = ev.weights([run.champion], run.neat_config)
            fit, counts = ev.evaluate_weights(w, champion_flags(run.champion, name), seeds)
        frames.append(pd.DataFrame({"morphology": name, "lifetime": np.arange(lifetimes),
                                    "fitness": fit[0], "n_A": counts[0, :, 0],
                                    "n_B": counts[0, :, 1], "n_C": counts[0, :, 2]}))
    table = pd.concat(frames, ignore_index=True)
    if write:
        _write(run, table)
    return table


def summary(table, own: str) -> dict:
    """Means, stds and the Welch test of the evolved-on morphology against the others."""
    by = table.groupby("morphology", sort=False)["fitness"]
    out = {"evolved_on": own,
           "mean": {k: float(v) for k, v in by.mean().items()},
           "std": {k: float(v) for k, v in by.std(ddof=0).items()}}
    own_fit = table.loc[table.morphology == own, "fitness"].to_numpy()
    others = table.loc[table.morphology != own, "fitness"].to_numpy()
    if len(own_fit):
        out["welch_own_vs_others"] = welch(own_fit, others)
        out["welch_own_vs_each"] = {
            m: welch(own_fit, table.loc[table.morphology == m, "fitness"].to_numpy())
            for m in out["mean"] if m != own}
        p = out["welch_own_vs_others"]["p"]
        worse = np.mean(others) < np.mean(own_fit) if len(others) else False
        out["morphologically_robust"] = bool(not (worse and p < 0.05))
    return out


def _write(run, table) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(run.path)
    atomic_write(path / "reevaluation.csv", table.to_csv(index=False))
    info = summary(table, run.config.morphology)
    atomic_write(path / "reevaluation.json", json.dumps(info, indent=2) + "\n")
    names = list(info["mean"])
    fig, ax = plt.subplots(figsize=(1.2 * len(names) + 2, 4))
    colours = ["tab:red" if m == run.config.morphology else "tab:blue" for m in names]
    ax.bar(names, [info["mean"][m] for m in names], yerr=[info["std"][m] for m in names],
           color=colours, capsize=4)
    ax.set_xlabel("morphology run on")
    ax.set_ylabel("fitness (mean ± std)")
    p = info.get("welch_own_vs_others", {}).get("p", float("nan"))
    ax.set_title(f"champion of {run.config.task}, morphology {run.config.morphology} "
                 f"(Welch p = {p:.3g})")
    ax.grid(axis="y", alpha=0.3)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")
    plt.close(fig)
    atomic_write(path / "reevaluation.png", buf.getvalue())
