"""The scalability experiment: objects pushed by n robots in an 8 m × n/5 m arena, n/10 bridges, n/5 objects.

Usage: python experiments/terrain/scalability.py [--robots 100,200,...,1000] [--runs 100] [--time 1500]
       [--quick] [--workers W] [--out DIR]
The env step is the cost at large n (benchmarks/terrain_throughput.py), and the paper's budget
is days of CPU: pick ``--robots`` and ``--runs`` to fit. Writes runs.csv, summary.csv,
summary.json (with the least-squares line of objects pushed on n) and scalability.png
(docs/self-assembly.md).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from experiments.terrain.common import (
    Budget,
    Experiment,
    Run,
    Settings,
    main,
    mean_sd,
    pyplot,
    save_figure,
    table,
    write_summary,
)

PAPER = {"slope": 0.117}
"""Christensen et al.: objects pushed grow linearly with n, about 0.117·n."""


def line_fit(xs: list[float], ys: list[float]) -> dict[str, float]:
    """The least-squares line ``y = slope·x + intercept`` and its r² (NaN where undefined)."""
    nan = {"slope": math.nan, "intercept": math.nan, "r2": math.nan}
    if len(set(xs)) < 2:
        return nan
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    sxx = sum((x - mx) ** 2 for x in xs)
    slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys, strict=True)) / sxx
    intercept = my - slope * mx
    sst = sum((y - my) ** 2 for y in ys)
    sse = sum((y - slope * x - intercept) ** 2 for x, y in zip(xs, ys, strict=True))
    # every run pushing the same count leaves nothing to explain
    return {"slope": slope, "intercept": intercept, "r2": 1 - sse / sst if sst > 0 else math.nan}


def rows_of(runs: list[Run]) -> list[dict[str, float]]:
    """A summary row per robot count."""
    groups: dict[int, list[Run]] = {}
    for r in runs:
        groups.setdefault(r.job.robots, []).append(r)
    rows = []
    for n, group in sorted(groups.items()):
        m, sd = mean_sd([r.pushed for r in group])
        rows.append({"robots": n, "runs": len(group), "objects": group[0].objects, "pushed_mean": m,
                     "pushed_sd": sd, "pushed_per_robot": m / n, "paper_pushed": PAPER["slope"] * n,
                     "casualty_rate_pct": 100 * sum(r.casualties for r in group) / (n * len(group))})
    return rows


def plot(runs: list[Run], rows: list[dict[str, float]], fit: dict[str, float], s: Settings) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot([r.job.robots for r in runs], [r.pushed for r in runs], ".", color="tab:blue", alpha=0.3,
            label="a run")
    ns = [r["robots"] for r in rows]
    ax.errorbar(ns, [r["pushed_mean"] for r in rows], yerr=[r["pushed_sd"] for r in rows], fmt="o",
                color="tab:blue", capsize=3, label="mean ± sd")
    span = [0, max(ns)]
    if math.isfinite(fit["slope"]):
        ax.plot(span, [fit["intercept"] + fit["slope"] * x for x in span], "-", color="tab:blue",
                label=f"least squares: {fit['slope']:.3f}·n {fit['intercept']:+.2f} (r² {fit['r2']:.3f})")
    ax.plot(span, [PAPER["slope"] * x for x in span], "--", color="tab:red",
            label=f"paper: {PAPER['slope']}·n")
    ax.plot(span, [x / 5 for x in span], ":", color="grey", label="objects in the arena (n/5)")
    ax.set(xlabel="robots n", ylabel="objects pushed", xlim=(0, max(ns) * 1.05), ylim=(0, None),
           title=f"Scalability: {s.runs} run{'' if s.runs == 1 else 's'} per n, {s.seconds:g} s each")
    ax.legend(fontsize="small")
    save_figure(fig, s.out / "scalability.png")


def report(runs: list[Run], s: Settings) -> str:
    rows = rows_of(runs)
    fit = line_fit([float(r.job.robots) for r in runs], [float(r.pushed) for r in runs])
    write_summary(s.out, rows, {"experiment": "scalability", "runs": s.runs, "time_limit": s.seconds,
                                "robots": list(s.robots), "fit": fit, "paper": PAPER})
    plot(runs, rows, fit, s)
    head = ["robots", "runs", "objects", "pushed", "sd", "paper 0.117n", "casualties %"]
    body = [(r["robots"], r["runs"], r["objects"], r["pushed_mean"], r["pushed_sd"], r["paper_pushed"],
             r["casualty_rate_pct"]) for r in rows]
    line = ("least squares: too few robot counts for a line" if not math.isfinite(fit["slope"]) else
            f"least squares: pushed = {fit['slope']:.4f}·n {fit['intercept']:+.3f}, r² = {fit['r2']:.3f} "
            f"(paper: about {PAPER['slope']}·n)")
    return table(head, body) + "\n" + line


EXPERIMENT = Experiment(
    name="scalability", description=__doc__.splitlines()[0], arena="scalable",
    full=Budget(runs=100, seconds=1500.0, robots=tuple(range(100, 1001, 100))),
    quick=Budget(runs=2, seconds=5.0, robots=(10, 20)),
    report=report, robots_step=10)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
