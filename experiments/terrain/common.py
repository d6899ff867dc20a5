"""What the terrain experiments share: the command line, the parallel runner, a resumable runs.csv, plots."""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import multiprocessing
import os
import sys
import tempfile
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

__all__ = ["COLUMNS", "Budget", "Experiment", "ExperimentError", "Job", "Run", "Settings", "atomic_write",
           "execute", "main", "mean_sd", "pyplot", "read_runs", "save_figure", "table", "write_runs",
           "write_summary"]

COLUMNS = ("arena", "robots", "seed", "time_limit", "pushed", "objects", "push_times", "casualties",
           "seconds")
"""The columns of ``runs.csv``, one row a run; ``push_times`` is space-separated, earliest first."""


class ExperimentError(ValueError):
    """An experiment that cannot run as asked: its output directory holds something else."""


@dataclass(frozen=True, order=True)
class Job:
    """One run of the scenario to do."""

    arena: str
    """``basic`` or ``scalable``."""
    robots: int
    """s-bots in the arena."""
    seed: int
    """Seed of the arena, the robots' placement and the script's draws."""
    time_limit: float
    """Simulated seconds at most."""


@dataclass(frozen=True)
class Run:
    """What one run achieved: a row of ``runs.csv``."""

    job: Job
    """The run it is."""
    pushed: int
    """Objects pushed across the band."""
    objects: int
    """Objects in the arena."""
    push_times: tuple[float, ...]
    """When each was pushed (s), earliest first."""
    casualties: int
    """Robots that fell."""
    seconds: float
    """Simulated seconds it lasted: the limit, or less once every object was pushed or every robot fell."""

    @property
    def complete(self) -> bool:
        """Every object was pushed."""
        return self.pushed == self.objects

    @property
    def completion(self) -> float:
        """When the last object was pushed, censored at the time limit when some never were."""
        return self.push_times[-1] if self.complete and self.push_times else self.job.time_limit

    def row(self) -> dict[str, str]:
        j = self.job
        # repr round-trips floats, so a resumed file reads back to the same runs
        return {"arena": j.arena, "robots": str(j.robots), "seed": str(j.seed),
                "time_limit": repr(j.time_limit), "pushed": str(self.pushed), "objects": str(self.objects),
                "push_times": " ".join(repr(t) for t in self.push_times),
                "casualties": str(self.casualties), "seconds": repr(self.seconds)}

    @classmethod
    def from_row(cls, row: dict[str, str]) -> Run:
        job = Job(row["arena"], int(row["robots"]), int(row["seed"]), float(row["time_limit"]))
        times = tuple(float(t) for t in row["push_times"].split())
        return cls(job, int(row["pushed"]), int(row["objects"]), times, int(row["casualties"]),
                   float(row["seconds"]))


def execute_job(job: Job) -> Run:
    """Run one job (in whichever process is given it)."""
    # imported here, not above, so that --help and bad input answer at once
    from swarmenv.terrain.scenario import run_scenario

    s = run_scenario(job.robots, job.arena, job.seed, job.time_limit)
    return Run(job, s.pushed, s.objects, tuple(float(t) for t in s.times), s.casualties, float(s.seconds))


def atomic_write(path: Path, data: str | bytes) -> Path:
    """Write ``path`` so that a reader (a resumed experiment) sees the old content or the new, never torn."""
    path.parent.mkdir(parents=True, exist_ok=True)
    raw = data.encode() if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def write_runs(path: Path, runs: Iterable[Run]) -> None:
    """``runs.csv``, sorted by robots then seed: its bytes do not depend on the order the runs finished in."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for run in sorted(runs, key=lambda r: r.job):
        writer.writerow(run.row())
    atomic_write(path, buf.getvalue())


def read_runs(path: Path) -> dict[Job, Run]:
    """The runs already in ``path`` (none if it does not exist)."""
    if not path.exists():
        return {}
    try:
        with path.open(newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            if tuple(reader.fieldnames or ()) != COLUMNS:
                raise ExperimentError(f"{path} is not a runs file of these experiments: its columns are "
                                      f"{reader.fieldnames}, expected {list(COLUMNS)}")
            runs = [Run.from_row(row) for row in reader]
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        if isinstance(exc, ExperimentError):
            raise
        raise ExperimentError(f"{path} cannot be read as a runs file ({exc}); move it away to start afresh"
                              ) from exc
    return {r.job: r for r in runs}


def _pool(workers: int) -> ProcessPoolExecutor:
    """A fresh process per run (nothing carries over from one run to the next), forked from a
    server that imported the simulator once, so that a run does not pay for the imports."""
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload([__name__, "swarmenv.terrain.scenario"])
    return ProcessPoolExecutor(workers, mp_context=ctx, max_tasks_per_child=1)


def _run_jobs(jobs: Sequence[Job], workers: int, done: Callable[[Run], None], bar: tqdm) -> None:
    if workers == 1:
        for job in jobs:
            done(execute_job(job))
            bar.update()
        return
    pool = _pool(min(workers, len(jobs)))
    try:
        # the largest swarms first, so that the slowest runs do not start last
        pending = {pool.submit(execute_job, j) for j in sorted(jobs, key=lambda j: (-j.robots, j.seed))}
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                done(f.result())
                bar.update()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def execute(jobs: Sequence[Job], path: Path, workers: int, desc: str, progress: bool = True) -> list[Run]:
    """The runs of ``jobs``: those already in ``path`` are kept, the others run on ``workers``
    processes, and ``path`` is rewritten (atomically) after each, so a killed experiment resumes."""
    have = read_runs(path)
    if jobs:
        want = jobs[0]
        # one file, one arena and time limit: a summary never mixes runs of different lengths
        clash = next((j for j in have if (j.arena, j.time_limit) != (want.arena, want.time_limit)), None)
        if clash is not None:
            raise ExperimentError(f"{path} holds runs of the {clash.arena} arena with a "
                                  f"{clash.time_limit:g} s limit, not {want.arena} with "
                                  f"{want.time_limit:g} s: pass the same --time or another --out")
    todo = [j for j in jobs if j not in have]
    if have and todo and progress:
        print(f"{path}: {len(jobs) - len(todo)} of {len(jobs)} runs already done, resuming", file=sys.stderr)

    def done(run: Run) -> None:
        have[run.job] = run
        write_runs(path, have.values())

    with tqdm(total=len(todo), desc=desc, unit="run", disable=not progress or not todo,
              dynamic_ncols=True) as bar:
        if todo:
            _run_jobs(todo, workers, done, bar)
    if not path.exists():
        write_runs(path, have.values())
    return [have[j] for j in jobs]


def mean_sd(values: Sequence[float]) -> tuple[float, float]:
    """Mean and sample standard deviation (NaN where there are too few values)."""
    n = len(values)
    if n == 0:
        return math.nan, math.nan
    m = sum(values) / n
    if n == 1:
        return m, math.nan
    return m, math.sqrt(sum((v - m) ** 2 for v in values) / (n - 1))


def _plain(value: Any) -> Any:
    """JSON has no NaN: missing numbers are null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def write_summary(out: Path, rows: list[dict[str, Any]], extra: dict[str, Any]) -> None:
    """``summary.csv`` (the rows), ``summary.json`` (the rows and ``extra``: settings, fits, the paper's)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: "" if isinstance(v, float) and not math.isfinite(v) else v
                         for k, v in row.items()})
    atomic_write(out / "summary.csv", buf.getvalue())
    atomic_write(out / "summary.json", json.dumps(_plain({**extra, "rows": rows}), indent=2) + "\n")


def table(headers: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A plain text table, numbers right-aligned."""
    def cell(v: Any) -> str:
        if isinstance(v, float):
            return "-" if not math.isfinite(v) else f"{v:.1f}" if abs(v) >= 10 else f"{v:.2f}"
        return "-" if v is None else str(v)
    body = [[cell(v) for v in r] for r in rows]
    widths = [max(len(h), *(len(r[i]) for r in body)) if body else len(h) for i, h in enumerate(headers)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(headers, widths, strict=True))]
    lines += ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in body]
    return "\n".join(lines)


def pyplot():
    """matplotlib's pyplot on the Agg backend: the experiments write PNGs, headless or not."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: Path) -> Path:
    """Write ``fig`` as a PNG, atomically, and close it."""
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return atomic_write(path, buf.getvalue())


@dataclass(frozen=True)
class Budget:
    """How much an experiment runs."""

    runs: int
    """Runs (seeds 0..runs-1) of each robot count."""
    seconds: float
    """Simulated seconds each run may last."""
    robots: tuple[int, ...]
    """Robot counts."""


@dataclass(frozen=True)
class Settings:
    """One invocation's settings, from the command line."""

    runs: int
    """Runs of each robot count."""
    seconds: float
    """Time limit of each run (s)."""
    robots: tuple[int, ...]
    """Robot counts."""
    workers: int
    """Processes running at once (1: this one)."""
    out: Path
    """Directory the experiment writes into."""
    quick: bool
    """The tiny budget was asked for."""
    progress: bool
    """Show a progress bar."""


@dataclass(frozen=True)
class Experiment:
    """One of the scenario's experiments: what it runs and how it reports."""

    name: str
    """Its name, and its default output directory under ``runs/terrain``."""
    description: str
    """A line for ``--help``."""
    arena: str
    """``basic`` or ``scalable``."""
    full: Budget
    """The paper's budget (the defaults)."""
    quick: Budget
    """The ``--quick`` budget: a check that the whole pipeline works."""
    report: Callable[[list[Run], Settings], str]
    """Writes the summary and the plots into ``settings.out`` and returns the table to print."""
    robots_option: bool = True
    """Whether ``--robots`` may change the robot counts."""
    robots_step: int = 1
    """Robot counts must be positive multiples of this (the scalable arena needs tens)."""


class _Parser(argparse.ArgumentParser):
    """argparse whose errors are one line, exit status 2."""

    def error(self, message: str):
        self.exit(2, f"error: {message} (see {self.prog} --help)\n")


def _whole(least: int, what: str) -> Callable[[str], int]:
    def check(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < least:
            raise argparse.ArgumentTypeError(f"{text!r} is not {what}: a whole number, at least {least}")
        return value
    return check


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text!r} is not a time limit: a positive, finite number "
                                         f"of seconds")
    return value


def _robot_list(step: int) -> Callable[[str], tuple[int, ...]]:
    def check(text: str) -> tuple[int, ...]:
        try:
            counts = tuple(int(p) for p in text.split(","))
        except ValueError:
            counts = ()
        if not counts or any(n < 1 or n % step for n in counts) or len(set(counts)) != len(counts):
            need = "whole numbers, at least 1" if step == 1 else f"multiples of {step}, at least {step}"
            raise argparse.ArgumentTypeError(f"{text!r} is not a list of robot counts: distinct {need}, "
                                             f"comma-separated")
        return counts
    return check


def parse(exp: Experiment, argv: Sequence[str] | None) -> Settings:
    """The settings of one invocation; bad input exits with status 2 and one line."""
    full, quick = exp.full, exp.quick
    p = _Parser(prog=f"python experiments/terrain/{exp.name}.py", description=exp.description)
    p.add_argument("--runs", type=_whole(1, "a number of runs"), default=None,
                   help=f"runs of each robot count, seeds 0..RUNS-1 (default {full.runs}; "
                        f"--quick {quick.runs})")
    p.add_argument("--time", type=_seconds, default=None, metavar="SECONDS",
                   help=f"simulated seconds a run may last (default {full.seconds:g}; "
                        f"--quick {quick.seconds:g})")
    if exp.robots_option:
        p.add_argument("--robots", type=_robot_list(exp.robots_step), default=None, metavar="N,N,...",
                       help=f"robot counts (default {','.join(map(str, full.robots))}; "
                            f"--quick {','.join(map(str, quick.robots))})")
    p.add_argument("--quick", action="store_true",
                   help="a tiny budget (a check that everything works, not a result); "
                        "flags given override it")
    p.add_argument("--workers", type=_whole(0, "a number of workers"), default=1,
                   help="runs at once, each in its own process; 0: one per core (default 1: in this process)")
    p.add_argument("--out", type=Path, default=None,
                   help=f"output directory (default runs/terrain/{exp.name}, or {exp.name}-quick "
                        f"with --quick); runs already in its runs.csv are not run again")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    a = p.parse_args(argv)
    budget = quick if a.quick else full
    workers = a.workers or len(os.sched_getaffinity(0))
    out = a.out or Path("runs", "terrain", f"{exp.name}-quick" if a.quick else exp.name)
    robots = getattr(a, "robots", None) or budget.robots
    return Settings(a.runs or budget.runs, a.time or budget.seconds, robots, workers, out, a.quick,
                    not a.no_progress)


def main(exp: Experiment, argv: Sequence[str] | None = None) -> int:
    """Run ``exp`` as the command line asks: the missing runs, then the summary, plots and table."""
    s = parse(exp, argv)
    jobs = [Job(exp.arena, n, seed, s.seconds) for n in s.robots for seed in range(s.runs)]
    try:
        if s.out.exists() and not s.out.is_dir():
            raise ExperimentError(f"--out {s.out} is a file, not a directory")
        s.out.mkdir(parents=True, exist_ok=True)
        runs = execute(jobs, s.out / "runs.csv", s.workers, exp.name, s.progress)
    except (ExperimentError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(exp.report(runs, s))
    print(f"wrote {s.out}/: runs.csv, summary.csv, summary.json and the plots")
    return 0
