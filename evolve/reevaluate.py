"""Re-evaluation across morphologies: the champion, unchanged, on every morphology's substrate."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from evolve.evaluation import Evaluator, champion_flags, env_morphology, generation_seeds
from evolve.results import atomic_write, pyplot, save_figure
from evolve.statistics import learned, robustness, welch
from swarmenv.controllers import BASELINES, make_baseline, run_lifetimes
from swarmenv.morphologies import get

__all__ = ["CHAMPION", "REEVALUATION_STREAM", "baseline_lifetimes", "reevaluate", "summary",
           "welch"]

CHAMPION = "champion"
"""The ``controller`` value of the champion's rows; the baselines' rows carry their names."""

REEVALUATION_STREAM = 1_000_000
"""Re-evaluation layouts come from this 'generation' of the run's seed: new, never evolved on."""


def baseline_lifetimes(task: str, morphology: str, robots: int, steps: int, seeds: list[int],
                       seed: int, baselines: Sequence[str] = BASELINES) -> dict[str, tuple]:
    """The baselines on the given layouts: ``{name: (fitness [L], counts [L, 3])}``.

    A baseline that cannot run on the morphology (``reactive`` needs a sensor that sees
    blocks) is left out. ``seed`` seeds the ``random`` baseline.
    """
    import swarmenv

    m = env_morphology(morphology)
    env = swarmenv.batched_env(f"construction-{task}", n_worlds=len(seeds), morphology=m,
                               n_robots=robots, lifetime=steps)
    out = {}
    for name in baselines:
        try:
            controller = make_baseline(name, m, seed=seed)
        except ValueError:
            continue
        res = run_lifetimes(env, controller, seed=list(seeds))
        out[name] = (res.fitness, res.counts)
    return out


def reevaluate(run, morphologies: Sequence[str | int] = ("1", "2", "3", "4", "5"),
               lifetimes: int = 20, steps: int | None = None, workers: int | None = None,
               write: bool = True, baselines: Sequence[str] = BASELINES):
    """Run the champion of ``run`` (a :class:`evolve.Run` or its directory) on each morphology,
    with the baselines beside it.

    Every morphology and controller sees the same ``lifetimes`` new layouts, never evolved or
    selected on. Returns a DataFrame with columns controller (``champion`` or a baseline's
    name), morphology, lifetime, fitness, n_A, n_B, n_C; with ``write`` also saves
    ``reevaluation.csv``, ``reevaluation.png`` and ``reevaluation.json`` (see
    :func:`summary`) in the run directory.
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

    def rows(controller: str, name: str, fit: np.ndarray, counts: np.ndarray):
        return pd.DataFrame({"controller": controller, "morphology": name,
                             "lifetime": np.arange(lifetimes), "fitness": fit,
                             "n_A": counts[:, 0], "n_B": counts[:, 1], "n_C": counts[:, 2]})

    frames = []
    for name in names:
        with Evaluator(cfg.task, name, cfg.robots, steps, workers or cfg.workers, cfg.backend,
                       cfg.threshold, cfg.max_weight) as ev:
            w = ev.weights([run.champion], run.neat_config)
            fit, counts = ev.evaluate_weights(w, champion_flags(run.champion, name), seeds)
        frames.append(rows(CHAMPION, name, fit[0], counts[0]))
        for base, (bfit, bcounts) in baseline_lifetimes(cfg.task, name, cfg.robots, steps, seeds,
                                                        cfg.seed, baselines).items():
            frames.append(rows(base, name, bfit, bcounts))
    table = pd.concat(frames, ignore_index=True)
    if write:
        _write(run, table)
    return table


def _fitness(table, controller: str, morphology: str | None = None,
             exclude: str | None = None) -> np.ndarray:
    rows = table.controller == controller
    if morphology is not None:
        rows &= table.morphology == morphology
    if exclude is not None:
        rows &= table.morphology != exclude
    return table.loc[rows, "fitness"].to_numpy()


def summary(table, own: str) -> dict:
    """What re-evaluation says of the champion evolved on morphology ``own``.

    ``mean`` and ``std`` per morphology (the champion's), ``baselines`` (mean per baseline
    and morphology), ``learned`` (the champion beats ``reactive`` on its own morphology,
    Welch p < 0.05), the Welch tests of own morphology against the others together and each
    apart, and ``verdict``: robust, not robust, undetermined, or "no learning" where the
    champion did not beat ``reactive`` (then robustness means nothing).
    ``morphologically_robust`` is the verdict as a bool (None unless it is robust or not).
    """
    if "controller" not in table:  # a table written before the baselines were added
        table = table.assign(controller=CHAMPION)
    champ = table[table.controller == CHAMPION]
    by = champ.groupby("morphology", sort=False)["fitness"]
    out = {"evolved_on": own,
           "mean": {k: float(v) for k, v in by.mean().items()},
           "std": {k: float(v) for k, v in by.std(ddof=0).items()},
           "baselines": {}}
    for base in dict.fromkeys(table.controller):
        if base != CHAMPION:
            sub = table[table.controller == base].groupby("morphology", sort=False)["fitness"]
            out["baselines"][base] = {k: float(v) for k, v in sub.mean().items()}
    own_fit = _fitness(table, CHAMPION, own)
    if len(own_fit):
        reactive = _fitness(table, "reactive", own)
        out["welch_vs_reactive"] = welch(own_fit, reactive) if len(reactive) else None
        out["learned"] = learned(own_fit, reactive if len(reactive) else None)
        others = _fitness(table, CHAMPION, exclude=own)
        out["welch_own_vs_others"] = welch(own_fit, others)
        out["welch_own_vs_each"] = {m: welch(own_fit, _fitness(table, CHAMPION, m))
                                    for m in out["mean"] if m != own}
        out["verdict"] = robustness(own_fit, others, out["learned"]) if len(others) else (
            "no learning" if out["learned"] is False else "undetermined")
        out["morphologically_robust"] = {"robust": True, "not robust": False}.get(out["verdict"])
    return out


def _write(run, table) -> None:
    plt = pyplot()
    path = Path(run.path)
    atomic_write(path / "reevaluation.csv", table.to_csv(index=False))
    info = summary(table, run.config.morphology)
    atomic_write(path / "reevaluation.json", json.dumps(info, indent=2) + "\n")
    names = list(info["mean"])
    bases = list(info["baselines"])
    width = 0.8 / (1 + len(bases))
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(1.6 * len(names) + 2, 4))
    colours = ["tab:red" if m == run.config.morphology else "tab:blue" for m in names]
    ax.bar(x, [info["mean"][m] for m in names], width, yerr=[info["std"][m] for m in names],
           color=colours, capsize=4, label="champion (red: evolved on)")
    for i, base in enumerate(bases, start=1):
        ax.bar(x + i * width, [info["baselines"][base].get(m, np.nan) for m in names], width,
               color=str(0.35 + 0.2 * i), label=base)
    ax.set_xticks(x + 0.4 - width / 2, names)
    ax.legend(fontsize=8)
    ax.set_xlabel("morphology run on")
    ax.set_ylabel("fitness (mean ± std)")
    p = (info.get("welch_own_vs_others") or {}).get("p", float("nan"))
    ax.set_title(f"champion of {run.config.task}, morphology {run.config.morphology}: "
                 f"{info.get('verdict', '?')} (Welch p = {p:.3g})")
    ax.grid(axis="y", alpha=0.3)
    save_figure(fig, path / "reevaluation.png")
