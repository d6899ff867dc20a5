"""Sensor damage: a champion with 1, 2, 3 of its sensors disabled, several draws each, against itself intact.

A disabled sensor reads 0 (``Morphology.disabled``): the substrate and the observation layout
stay as evolved, the way a broken sensor leaves the robot's controller. Every draw runs on the
same new layouts as the intact champion and the baselines, so the differences are the damage.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from evolve.evaluation import Evaluator, champion_flags, env_morphology, generation_seeds
from evolve.results import atomic_write, pyplot, save_figure
from evolve.statistics import ALPHA, holm, learned, welch

__all__ = ["DAMAGE_STREAM", "damage", "damage_draws", "damage_summary", "damage_sweep"]

DAMAGE_STREAM = 1_000_001
"""Damage layouts come from this 'generation' of the run's seed: never evolved or selected on."""


def damage_draws(n_sensors: int, usable: Sequence[int], counts: Sequence[int], draws: int,
                 seed: int) -> list[tuple[int, ...]]:
    """Sets of sensor indices to disable: for each count ``k``, ``draws`` distinct random
    ``k``-subsets of ``usable`` (all of them where there are no more than ``draws``)."""
    rng = np.random.default_rng(seed)
    out: list[tuple[int, ...]] = []
    usable = sorted(usable)
    for k in counts:
        if not 1 <= k <= len(usable):
            raise ValueError(f"cannot disable {k} of {len(usable)} working sensors "
                             f"(morphology of {n_sensors}); give counts from 1 to {len(usable)}")
        every = list(itertools.combinations(usable, k))
        if len(every) <= draws:
            out.extend(every)
        else:
            picks = rng.choice(len(every), size=draws, replace=False)
            out.extend(every[i] for i in sorted(picks))
    return out


def damage(run, counts: Sequence[int] = (1, 2, 3), draws: int = 5, lifetimes: int = 20,
           seed: int = 0, workers: int | None = None, write: bool = True):
    """Run the champion of ``run`` intact and with sensors disabled; see the module.

    Returns a DataFrame (``disabled`` count, ``draw``, ``sensors`` disabled by label,
    ``lifetime``, ``fitness``); with ``write`` also ``damage.csv``, ``damage.json`` (see
    :func:`damage_summary`) and ``damage.png`` in the run directory.
    """
    import pandas as pd

    from evolve.loop import load_run
    from evolve.reevaluate import baseline_lifetimes

    if not hasattr(run, "champion"):
        run = load_run(run)
    if run.champion is None:
        raise ValueError(f"{run.path} has no champion yet (no generation has finished)")
    if draws < 1:
        raise ValueError(f"draws must be >= 1, got {draws}")
    if lifetimes < 2:
        raise ValueError(f"lifetimes must be >= 2 (the t-tests need two), got {lifetimes}")
    cfg = run.config
    morphology = env_morphology(cfg.morphology)
    own = champion_flags(run.champion, cfg.morphology)
    base = np.ones(len(morphology), dtype=bool) if own is None else own[0]
    sets = damage_draws(len(morphology), np.flatnonzero(base).tolist(), counts, draws,
                        seed + 7919 * cfg.seed)
    seeds = generation_seeds(cfg.seed, DAMAGE_STREAM, lifetimes)
    flags = np.repeat(base[None], 1 + len(sets), axis=0)
    for row, off in enumerate(sets, start=1):
        flags[row, list(off)] = False
    with Evaluator(cfg.task, cfg.morphology, cfg.robots, cfg.steps, workers or cfg.workers,
                   cfg.backend, cfg.threshold, cfg.max_weight) as ev:
        w = ev.weights([run.champion], run.neat_config)
        w = type(w)(*(t.expand(len(flags), *t.shape[1:]).contiguous() for t in
                      (w.w_ih, w.b_h, w.w_ho, w.b_o)))
        fit, _ = ev.evaluate_weights(w, flags, seeds)
    labels = [s.label for s in morphology.sensors]
    frames = [pd.DataFrame({"disabled": 0, "draw": 0, "sensors": "", "lifetime": range(lifetimes),
                            "fitness": fit[0]})]
    per_count: dict[int, int] = {}
    for row, off in enumerate(sets, start=1):
        draw = per_count.setdefault(len(off), 0)
        per_count[len(off)] += 1
        frames.append(pd.DataFrame({"disabled": len(off), "draw": draw,
                                    "sensors": ",".join(labels[i] for i in off),
                                    "lifetime": range(lifetimes), "fitness": fit[row]}))
    table = pd.concat(frames, ignore_index=True)
    if write:
        react = baseline_lifetimes(cfg.task, cfg.morphology, cfg.robots, cfg.steps, seeds,
                                   cfg.seed, ("reactive",)).get("reactive")
        _write(run, table, None if react is None else react[0])
    return table


def damage_summary(table, reactive=None, alpha: float = ALPHA) -> dict:
    """Per count of disabled sensors: mean, sd, n (over draws and lifetimes), Welch against
    the intact champion with Holm's correction over the counts, and whether the damaged
    champion still beats ``reactive`` (intact baseline, same layouts)."""
    intact = table[table.disabled == 0].fitness.to_numpy()
    rows = {}
    for k, sub in table.groupby("disabled"):
        f = sub.fitness.to_numpy()
        rows[int(k)] = {"mean": float(f.mean()), "sd": float(f.std(ddof=1)) if len(f) > 1 else
                        None, "n": len(f), "draws": int(sub.draw.nunique())}
        if k:
            rows[int(k)]["vs_intact"] = welch(f, intact)
        if reactive is not None:
            rows[int(k)]["beats_reactive"] = learned(f, reactive, alpha)
    damaged = [k for k in rows if k]
    adjusted = holm([rows[k]["vs_intact"]["p"] for k in damaged])
    for k, p in zip(damaged, adjusted, strict=True):
        rows[k]["p_holm"] = float(p)
        rows[k]["worse"] = bool(rows[k]["mean"] < rows[0]["mean"] and p < alpha)
    out = {"counts": rows}
    if reactive is not None:
        out["reactive_mean"] = float(np.mean(reactive))
    return out


def _write(run, table, reactive) -> None:
    plt = pyplot()
    path = Path(run.path)
    atomic_write(path / "damage.csv", table.to_csv(index=False))
    info = damage_summary(table, reactive)
    atomic_write(path / "damage.json", json.dumps(info, indent=2) + "\n")
    counts = sorted(info["counts"])
    fig, ax = plt.subplots(figsize=(1.3 * len(counts) + 2, 3.5))
    ax.boxplot([table[table.disabled == k].fitness.to_numpy() for k in counts])
    ax.set_xticks(range(1, len(counts) + 1), [str(k) for k in counts])
    if reactive is not None:
        ax.axhline(np.mean(reactive), color="tab:gray", ls="--", label="reactive, intact")
        ax.legend(fontsize=8)
    ax.set_xlabel("sensors disabled")
    ax.set_ylabel("fitness on new layouts")
    ax.set_title(f"champion of {run.config.task}, morphology {run.config.morphology}: damage")
    ax.grid(axis="y", alpha=0.3)
    save_figure(fig, path / "damage.png")


def damage_sweep(sweep_dir: str | Path, counts: Sequence[int] = (1, 2, 3), draws: int = 5,
                 lifetimes: int = 20, seed: int = 0, workers: int | None = None):
    """:func:`damage` for every finished cell of a sweep (cells already damaged with the same
    settings are read back), then ``damage.csv`` (all cells, long) and per task
    ``damage-<task>.csv`` (evolved-on × sensors disabled, means) in the sweep directory."""
    import pandas as pd

    from evolve.sweep import cells

    sweep_dir = Path(sweep_dir)
    settings = {"counts": list(counts), "draws": draws, "lifetimes": lifetimes, "seed": seed}
    frames = []
    for cell, path in sorted(cells(sweep_dir).items(), key=lambda kv: kv[0].name):
        marker = path / "damage-settings.json"
        if marker.is_file() and json.loads(marker.read_text()) == settings:
            table = pd.read_csv(path / "damage.csv", keep_default_na=False)
        else:
            table = damage(path, counts, draws, lifetimes, seed, workers)
            atomic_write(marker, json.dumps(settings) + "\n")
        frames.append(table.assign(task=cell.task, evolved_on=cell.morphology, seed=cell.seed))
    if not frames:
        raise ValueError(f"{sweep_dir} has no finished cell yet")
    table = pd.concat(frames, ignore_index=True)
    cols = ["task", "evolved_on", "seed", "disabled", "draw", "sensors", "lifetime", "fitness"]
    atomic_write(sweep_dir / "damage.csv", table[cols].to_csv(index=False))
    for task, sub in table.groupby("task", sort=False):
        means = sub.groupby(["evolved_on", "disabled"])["fitness"].mean().unstack()
        atomic_write(sweep_dir / f"damage-{task}.csv", means.to_csv())
    return table[cols]
