"""The interference experiment: 4 to 30 robots in the basic arena, completion time and casualty rate.

Usage: python experiments/terrain/interference.py [--robots 4,6,...,30] [--runs 100] [--time 6000] [--quick]
       [--workers W] [--out DIR]
A run's completion time is when its last object was pushed, censored at the time limit where one
never was. Writes runs.csv, summary.csv, summary.json and interference.png (docs/self-assembly.md).
"""

from __future__ import annotations

import itertools
import statistics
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

PAPER = {"best_robots": 18, "casualty_rate_pct": {4: 0.25, 30: 20.9}}
"""Christensen et al.'s figures: the robot count with the shortest completion, casualties at 4 and 30."""


def by_robots(runs: list[Run]) -> dict[int, list[Run]]:
    groups: dict[int, list[Run]] = {}
    for r in runs:
        groups.setdefault(r.job.robots, []).append(r)
    return dict(sorted(groups.items()))


def rows_of(runs: list[Run]) -> list[dict[str, float]]:
    """A summary row per robot count."""
    rows = []
    for n, group in by_robots(runs).items():
        times = [r.completion for r in group]
        m, sd = mean_sd(times)
        pushed, _ = mean_sd([r.pushed for r in group])
        rows.append({"robots": n, "runs": len(group), "complete": sum(r.complete for r in group),
                     "completion_mean": m, "completion_sd": sd, "completion_median": statistics.median(times),
                     "pushed_mean": pushed,
                     "casualty_rate_pct": 100 * sum(r.casualties for r in group) / (n * len(group)),
                     "paper_casualty_rate_pct": PAPER["casualty_rate_pct"].get(n, float("nan"))})
    return rows


def plot(runs: list[Run], rows: list[dict[str, float]], s: Settings) -> None:
    plt = pyplot()
    groups = by_robots(runs)
    ns = list(groups)
    fig, ax = plt.subplots(figsize=(9, 4.5))
    rate = ax.twinx()
    # casualty bars behind the completion times, on their own axis
    ax.set_zorder(rate.get_zorder() + 1)
    ax.patch.set_visible(False)
    width = 0.8 * min((b - a for a, b in itertools.pairwise(ns)), default=2)
    rate.bar(ns, [r["casualty_rate_pct"] for r in rows], width=width, color="tab:red", alpha=0.25,
             label="casualty rate (ours)")
    paper = PAPER["casualty_rate_pct"]
    rate.plot(list(paper), list(paper.values()), "x", color="tab:red", markersize=9,
              label="casualty rate (paper)")
    rate.set_ylabel("casualties (% of robots)")
    ax.boxplot([[r.completion for r in groups[n]] for n in ns], positions=ns, widths=width * 0.6,
               manage_ticks=False)
    # beside the boxes, not over them
    ax.errorbar([n + width * 0.45 for n in ns], [r["completion_mean"] for r in rows],
                yerr=[r["completion_sd"] for r in rows], fmt="o-",
                color="tab:blue", capsize=3, label="completion time, mean ± sd")
    ax.axvline(PAPER["best_robots"], color="grey", linestyle=":",
               label=f"paper's best ({PAPER['best_robots']})")
    ax.axhline(s.seconds, color="black", linewidth=0.8, linestyle="--", label="time limit (censored runs)")
    ax.set(xlabel="robots", ylabel="completion time (s)", xticks=ns, ylim=(0, s.seconds * 1.05),
           title=f"Interference: {s.runs} run{'' if s.runs == 1 else 's'} per robot count, "
                 f"{s.seconds:g} s each")
    lines = ax.get_legend_handles_labels()
    bars = rate.get_legend_handles_labels()
    ax.legend(lines[0] + bars[0], lines[1] + bars[1], loc="upper center", bbox_to_anchor=(0.5, -0.12),
              ncol=3, fontsize="small")
    save_figure(fig, s.out / "interference.png")


def report(runs: list[Run], s: Settings) -> str:
    rows = rows_of(runs)
    # with no run complete, every mean is the limit and there is no best count to speak of
    done = [r for r in rows if r["complete"]]
    best = min(done, key=lambda r: (r["completion_mean"], r["robots"]))["robots"] if done else None
    write_summary(s.out, rows, {"experiment": "interference", "runs": s.runs, "time_limit": s.seconds,
                                "robots": list(s.robots), "best_robots": best, "paper": PAPER})
    plot(runs, rows, s)
    head = ["robots", "runs", "complete", "completion", "sd", "median", "casualties %", "paper %"]
    body = [(r["robots"], r["runs"], r["complete"], r["completion_mean"], r["completion_sd"],
             r["completion_median"], r["casualty_rate_pct"], r["paper_casualty_rate_pct"]) for r in rows]
    verdict = (f"shortest mean completion with {best} robots" if best is not None else
               "no run pushed every object")
    return (table(head, body) + f"\n{verdict} (paper: best near {PAPER['best_robots']} robots); "
            f"completion is censored at {s.seconds:g} s")


EXPERIMENT = Experiment(
    name="interference", description=__doc__.splitlines()[0], arena="basic",
    full=Budget(runs=100, seconds=6000.0, robots=(4, 6, 8, 10, 14, 18, 22, 26, 30)),
    quick=Budget(runs=2, seconds=10.0, robots=(4, 6)),
    report=report)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
