"""What a run writes: atomic files, stats.csv, the champion (pickle and JSON) and plots."""

from __future__ import annotations

import csv
import io
import json
import os
import pickle
import tempfile
from pathlib import Path
from typing import Any

import neat

__all__ = ["STATS_COLUMNS", "atomic_write", "champion_json", "plot_fitness", "pyplot",
           "read_stats", "save_figure", "write_champion", "write_stats"]

STATS_COLUMNS = ("generation", "best_fitness", "mean_fitness", "std_fitness", "validation_best",
                 "champion_validation", "n_species", "seconds")
"""``validation_best``: the generation's best held-out score; ``champion_validation``: the
champion's (both the training fitness where the run has no held-out layouts)."""


def atomic_write(path: str | Path, data: bytes | str) -> Path:
    """Write a file so that readers see the old or the new content, never a torn one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    raw = data.encode() if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def write_stats(path: str | Path, rows: list[dict[str, Any]]) -> None:
    """``stats.csv``: one row a generation."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=STATS_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: row[k] for k in STATS_COLUMNS})
    atomic_write(path, buf.getvalue())


def read_stats(path: str | Path):
    """``stats.csv`` as a pandas DataFrame."""
    import pandas as pd

    return pd.read_csv(path)


def champion_json(genome: neat.DefaultGenome, config: neat.Config, **extra: Any) -> dict:
    """A readable description of a genome: nodes, connections, activations, sensor flags."""
    gc = config.genome_config
    desc: dict[str, Any] = {
        "key": genome.key,
        "fitness": genome.fitness,
        "inputs": gc.input_keys,
        "outputs": gc.output_keys,
        "nodes": [{"key": k, "activation": n.activation, "aggregation": n.aggregation,
                   "bias": n.bias, "response": n.response}
                  for k, n in sorted(genome.nodes.items())],
        "connections": [{"in": a, "out": b, "weight": c.weight, "enabled": c.enabled}
                        for (a, b), c in sorted(genome.connections.items())],
    }
    if hasattr(genome, "sensor_flags"):
        desc["sensor_flags"] = [bool(f) for f in genome.sensor_flags]
    desc.update(extra)
    return desc


def write_champion(run_dir: Path, genome: neat.DefaultGenome, config: neat.Config,
                   **extra: Any) -> None:
    """``champion.pkl`` (the neat genome) and ``champion.json``."""
    atomic_write(run_dir / "champion.pkl", pickle.dumps(genome))
    atomic_write(run_dir / "champion.json",
                 json.dumps(champion_json(genome, config, **extra), indent=2) + "\n")


def pyplot():
    """matplotlib's pyplot on the Agg backend (runs write PNGs, headless or not)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | Path) -> Path:
    """Write a figure as a PNG (atomically) and close it."""
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")
    plt.close(fig)
    return atomic_write(path, buf.getvalue())


def plot_fitness(rows: list[dict[str, Any]], path: str | Path, title: str = "") -> None:
    """``fitness.png``: best and mean (± std) fitness over the generations, and the held-out
    scores the champion is chosen on."""
    import numpy as np

    plt = pyplot()
    gen = np.array([r["generation"] for r in rows])
    best = np.array([r["best_fitness"] for r in rows])
    mean = np.array([r["mean_fitness"] for r in rows])
    std = np.array([r["std_fitness"] for r in rows])
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(gen, best, label="best", color="tab:red")
    ax.plot(gen, mean, label="mean", color="tab:blue")
    if all(r.get("validation_best") is not None for r in rows):
        ax.plot(gen, [r["validation_best"] for r in rows], label="best on held-out layouts",
                color="tab:green", lw=1)
        ax.plot(gen, [r["champion_validation"] for r in rows], label="champion, held-out",
                color="tab:green", ls="--")
    ax.fill_between(gen, mean - std, mean + std, color="tab:blue", alpha=0.2, label="mean ± std")
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness")
    ax.set_title(title)
    ax.legend()
    ax.grid(alpha=0.3)
    save_figure(fig, path)
