"""The basic experiment: 4 robots in the 8 m × 2 m arena, how often and when they push the two objects.

Usage: python experiments/terrain/basic.py [--runs 100] [--time 6000] [--quick] [--workers W] [--out DIR]
Writes runs.csv, summary.csv, summary.json, completion.png and outcomes.png (docs/self-assembly.md).
"""

from __future__ import annotations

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

ROBOTS = 4
PAPER = {"runs": 100, "both": 94, "one": 5, "none": 1, "first_mean": 1150.0, "first_sd": 310.0,
         "second_mean": 1803.0, "second_sd": 332.0, "casualty_rate_pct": 0.25}
"""Christensen et al.'s figures for this set-up (the casualty rate is their interference one at 4 robots)."""


def measures(runs: list[Run]) -> dict[str, float]:
    """The figures the paper gives, from our runs."""
    first = [r.push_times[0] for r in runs if r.pushed >= 1]
    second = [r.push_times[1] for r in runs if r.pushed >= 2]
    (m1, s1), (m2, s2) = mean_sd(first), mean_sd(second)
    fallen = sum(r.casualties for r in runs)
    return {"runs": len(runs), "both": sum(r.pushed >= 2 for r in runs),
            "one": sum(r.pushed == 1 for r in runs), "none": sum(r.pushed == 0 for r in runs),
            "first_mean": m1, "first_sd": s1, "second_mean": m2, "second_sd": s2,
            "casualty_rate_pct": 100 * fallen / max(1, sum(r.job.robots for r in runs))}


def plot(runs: list[Run], s: Settings) -> None:
    plt = pyplot()
    first = [r.push_times[0] for r in runs if r.pushed >= 1]
    second = [r.push_times[1] for r in runs if r.pushed >= 2]
    fig, (hist, box) = plt.subplots(1, 2, figsize=(10, 3.8))
    bins = [s.seconds * i / 30 for i in range(31)]
    hist.hist([first, second], bins=bins, label=[f"first object ({len(first)} runs)",
                                                 f"second object ({len(second)} runs)"])
    hist.set(xlabel="time pushed (s)", ylabel="runs", xlim=(0, s.seconds))
    hist.legend()
    box.boxplot([first, second])
    for x, key in ((1, "first"), (2, "second")):
        box.errorbar(x + 0.3, PAPER[f"{key}_mean"], yerr=PAPER[f"{key}_sd"], fmt="s", color="tab:red",
                     capsize=3, label="paper (mean ± sd)" if x == 1 else None)
    box.set_xticks([1, 2], ["first object", "second object"])
    box.set(ylabel="time pushed (s)", ylim=(0, s.seconds))
    box.legend(loc="upper left")
    fig.suptitle(f"Basic arena, {ROBOTS} robots: completion times over {len(runs)} runs of {s.seconds:g} s")
    save_figure(fig, s.out / "completion.png")

    fig, (out, cas) = plt.subplots(1, 2, figsize=(10, 3.5))
    m = measures(runs)
    labels = ["none", "one", "both"]
    out.bar(labels, [m[k] for k in labels], label="ours")
    out.set(xlabel="objects pushed", ylabel="runs", title=f"objects pushed ({len(runs)} runs)")
    counts = [sum(r.casualties == k for r in runs) for k in range(ROBOTS + 1)]
    cas.bar([str(k) for k in range(ROBOTS + 1)], counts)
    cas.set(xlabel="casualties in the run", ylabel="runs",
            title=f"casualties: {m['casualty_rate_pct']:.2f} % of robots (paper 0.25 %)")
    save_figure(fig, s.out / "outcomes.png")


def report(runs: list[Run], s: Settings) -> str:
    m = measures(runs)
    rows = [{"measure": k, "ours": v, "paper": PAPER[k]} for k, v in m.items()]
    write_summary(s.out, rows, {"experiment": "basic", "robots": ROBOTS, "runs": s.runs,
                                "time_limit": s.seconds, "measures": m, "paper": PAPER})
    plot(runs, s)
    text = table(["measure", "ours", "paper"], [(r["measure"], r["ours"], r["paper"]) for r in rows])
    if s.runs != PAPER["runs"]:
        text += f"\n(the paper's counts are of {PAPER['runs']} runs, ours of {s.runs})"
    return text


EXPERIMENT = Experiment(
    name="basic", description=__doc__.splitlines()[0], arena="basic",
    full=Budget(runs=100, seconds=6000.0, robots=(ROBOTS,)),
    quick=Budget(runs=2, seconds=20.0, robots=(ROBOTS,)),
    report=report, robots_option=False)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
