"""Sweeps: a run per (task, morphology, seed) cell, in parallel, each re-evaluated on every morphology.

A sweep directory holds ``sweep.toml`` (the grid and the run settings every cell shares) and
``cells/<task>-m<morphology>-s<seed>/``, a run directory per cell. A finished cell has its
re-evaluation (``reevaluation.csv`` and friends) and a ``cell.json`` marker; a cell in
progress has checkpoints. Running the same sweep again skips finished cells and resumes the
others, and because a run resumes to what it would have been uninterrupted, a sweep killed at
any moment ends with the results of one that never was.
"""

from __future__ import annotations

import dataclasses
import json
import os
import tomllib
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path

from evolve.backends import check_backend
from evolve.config import TASKS, EvolveConfig
from evolve.results import atomic_write
from swarmenv.morphologies import get

__all__ = ["RUN_SETTINGS", "Cell", "SweepError", "SweepSpec", "cells", "load_spec", "parse_seeds",
           "sweep"]

RUN_SETTINGS = ("generations", "population", "lifetimes", "steps", "robots", "layouts",
                "validation_lifetimes", "validation_top", "validation_pool", "validation_confirm",
                "validation_rank", "race_top", "race_lifetimes",
                "neat_config")
"""EvolveConfig fields a sweep may set for all its cells."""


class SweepError(ValueError):
    """A sweep that cannot run: a bad grid, or a directory that holds something else."""


@dataclass(frozen=True)
class Cell:
    """One run of the grid."""

    task: str
    """Construction preset."""
    morphology: str
    """Morphology evolved on."""
    seed: int
    """Run seed."""

    @property
    def name(self) -> str:
        """Its directory under ``cells/``."""
        return f"{self.task}-m{self.morphology}-s{self.seed}"


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep runs: the grid, the settings every cell shares, the re-evaluation."""

    tasks: tuple[str, ...]
    """Tasks of the grid."""
    morphologies: tuple[str, ...]
    """Morphologies evolved on, and every cell is re-evaluated on all of them."""
    seeds: tuple[int, ...]
    """Run seeds."""
    run: dict = field(default_factory=dict)
    """EvolveConfig settings of every cell (a subset of :data:`RUN_SETTINGS`)."""
    reevaluation_lifetimes: int = 20
    """New layouts each finished cell is re-evaluated on, per morphology."""

    def __post_init__(self) -> None:
        for name in ("tasks", "morphologies", "seeds"):
            if not getattr(self, name):
                raise SweepError(f"the sweep's {name} are empty; give at least one")
        unknown = sorted(set(self.tasks) - set(TASKS))
        if unknown:
            raise SweepError(f"unknown task(s) {', '.join(unknown)}; valid: {', '.join(TASKS)}")
        for m in self.morphologies:
            try:
                get(m)
            except (KeyError, ValueError) as exc:
                raise SweepError(str(exc).strip("'\"")) from exc
        bad = sorted(set(self.run) - set(RUN_SETTINGS))
        if bad:
            raise SweepError(f"unknown sweep setting(s) {', '.join(bad)}; valid: "
                             f"{', '.join(RUN_SETTINGS)}")
        if self.reevaluation_lifetimes < 2:
            raise SweepError("reevaluation_lifetimes must be >= 2 (the t-tests need two)")
        for c in self.cells:  # every cell's settings are valid before any runs
            self.config(c)

    @property
    def cells(self) -> list[Cell]:
        """Every cell, task-major."""
        return [Cell(t, m, s) for t in self.tasks for m in self.morphologies for s in self.seeds]

    def config(self, cell: Cell, workers: int = 1, backend: str = "processes") -> EvolveConfig:
        """The run settings of one cell."""
        try:
            return EvolveConfig(task=cell.task, morphology=cell.morphology, seed=cell.seed,
                                workers=workers, backend=backend, **self.run)
        except TypeError as exc:
            raise SweepError(str(exc)) from exc

    def to_toml(self) -> str:
        def value(v) -> str:
            if isinstance(v, str):
                return json.dumps(v)
            if isinstance(v, (list, tuple)):
                return "[" + ", ".join(value(x) for x in v) + "]"
            return "true" if v is True else "false" if v is False else repr(v)

        lines = ["# swarmenv HyperNEAT sweep (evolve.sweep)",
                 f"tasks = {value(self.tasks)}", f"morphologies = {value(self.morphologies)}",
                 f"seeds = {value(self.seeds)}",
                 f"reevaluation_lifetimes = {self.reevaluation_lifetimes}", "", "[run]"]
        lines += [f"{k} = {value(v)}" for k, v in sorted(self.run.items()) if v is not None]
        return "\n".join(lines) + "\n"


def parse_seeds(text: str) -> tuple[int, ...]:
    """``"0-4"``, ``"0,2,5"`` or a mix (``"0-2,7"``) as a tuple of seeds."""
    seeds: list[int] = []
    try:
        for part in filter(None, (p.strip() for p in text.split(","))):
            lo, dash, hi = part.partition("-")
            seeds.extend(range(int(lo), int(hi) + 1) if dash else [int(lo)])
    except ValueError:
        raise SweepError(f"bad seeds {text!r}; write them as 0-4, 0,2,5 or 0-2,7") from None
    return tuple(dict.fromkeys(seeds))


def load_spec(directory: str | Path) -> SweepSpec:
    """The spec of the sweep in ``directory`` (its ``sweep.toml``)."""
    path = Path(directory) / "sweep.toml"
    if not path.is_file():
        raise SweepError(f"{directory} is not a sweep directory (it has no sweep.toml)")
    data = tomllib.loads(path.read_text())
    return SweepSpec(tuple(data["tasks"]), tuple(str(m) for m in data["morphologies"]),
                     tuple(int(s) for s in data["seeds"]), dict(data.get("run", {})),
                     int(data["reevaluation_lifetimes"]))


def _claim(out: Path, spec: SweepSpec) -> None:
    """Make ``out`` this sweep's directory, or check that it already is."""
    if (out / "sweep.toml").is_file():
        held = load_spec(out)
        if held != spec:
            raise SweepError(f"{out} holds a different sweep ({_describe(held)}); give another "
                             "--out, or the same grid and settings to resume it")
        return
    if out.exists() and any(out.iterdir()):
        raise SweepError(f"{out} is not empty and holds no sweep; give a new or empty --out")
    atomic_write(out / "sweep.toml", spec.to_toml())


def _describe(spec: SweepSpec) -> str:
    run = ", ".join(f"{k}={v}" for k, v in sorted(spec.run.items()))
    return (f"tasks {','.join(spec.tasks)}, morphologies {','.join(spec.morphologies)}, seeds "
            f"{','.join(map(str, spec.seeds))}, {spec.reevaluation_lifetimes} re-evaluation "
            f"lifetimes{', ' + run if run else ''}")


def cells(directory: str | Path) -> dict[Cell, Path]:
    """The finished cells of a sweep and their run directories."""
    directory = Path(directory)
    spec = load_spec(directory)
    return {c: directory / "cells" / c.name for c in spec.cells
            if (directory / "cells" / c.name / "cell.json").is_file()}


def run_cell(out: str, spec: SweepSpec, cell: Cell, workers: int = 1) -> str:
    """Run (or resume) one cell to its end and re-evaluate it; returns its directory.

    Calling it again on a finished cell does nothing; on one in progress, resumes it.
    """
    import evolve
    from evolve.reevaluate import reevaluate

    path = Path(out) / "cells" / cell.name
    if (path / "cell.json").is_file():
        return str(path)
    if (path / "config.toml").is_file():
        run = evolve.run(run_dir=path, resume=True, generations=spec.config(cell).generations,
                         progress=False, workers=workers)
    else:
        run = evolve.run(spec.config(cell, workers), path, progress=False)
    reevaluate(run, spec.morphologies, lifetimes=spec.reevaluation_lifetimes, workers=workers)
    atomic_write(path / "cell.json", json.dumps({**dataclasses.asdict(cell),
                                                 "evaluated_on": list(spec.morphologies)}) + "\n")
    return str(path)


def sweep(out: str | Path, tasks: Sequence[str], morphologies: Sequence[str | int],
          seeds: Sequence[int], *, parallel: int = 0, cell_workers: int = 1,
          backend: str = "processes", reevaluation_lifetimes: int = 20, progress: bool = True,
          runner: Callable[..., str] | None = None, **run_settings) -> Path:
    """Run every (task, morphology, seed) cell into ``out`` and return it; see the module.

    ``run_settings`` are EvolveConfig fields shared by all cells (:data:`RUN_SETTINGS`).
    ``parallel`` cells run at once (0: as many as cores, or CPUs of the Ray cluster, allow
    at ``cell_workers`` each). ``backend="ray"`` runs each cell as a Ray task that Ray runs
    again elsewhere if its worker dies (it resumes from the cell's checkpoint). ``runner``
    replaces :func:`run_cell` (same arguments), only to inject faults in tests.
    """
    from tqdm.auto import tqdm

    spec = SweepSpec(tuple(tasks), tuple(str(get(str(m)).name) for m in morphologies),
                     tuple(int(s) for s in seeds),
                     {k: v for k, v in run_settings.items() if v is not None},
                     reevaluation_lifetimes)
    check_backend(backend)
    if cell_workers < 1:
        raise SweepError(f"cell_workers must be >= 1, got {cell_workers}")
    out = Path(out)
    _claim(out, spec)
    runner = runner or run_cell
    todo = [c for c in spec.cells if not (out / "cells" / c.name / "cell.json").is_file()]
    bar = tqdm(total=len(spec.cells), initial=len(spec.cells) - len(todo), unit="cell",
               desc=f"sweep {out.name}", disable=not progress)
    try:
        if backend == "ray":
            _sweep_ray(out, spec, todo, parallel, cell_workers, bar, runner)
        else:
            _sweep_local(out, spec, todo, parallel, cell_workers, bar, runner)
    finally:
        bar.close()
    return out


def _sweep_local(out: Path, spec: SweepSpec, todo: list[Cell], parallel: int, cell_workers: int,
                 bar, runner) -> None:
    import multiprocessing as mp

    from evolve.backends import _worker_init

    parallel = parallel or max(1, (os.cpu_count() or 1) // cell_workers)
    if parallel == 1 or len(todo) <= 1:
        for c in todo:
            bar.set_postfix_str(f"running {c.name}")
            runner(str(out), spec, c, cell_workers)
            bar.update(1)
        return
    with ProcessPoolExecutor(min(parallel, len(todo)), mp.get_context("spawn"),
                             initializer=_worker_init) as pool:
        pending = {pool.submit(runner, str(out), spec, c, cell_workers) for c in todo}
        while pending:
            bar.set_postfix_str(f"{min(parallel, len(pending))} running")
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                f.result()
                bar.update(1)


def _call(runner: Callable[..., str], *args) -> str:
    return runner(*args)


def _sweep_ray(out: Path, spec: SweepSpec, todo: list[Cell], parallel: int, cell_workers: int,
               bar, runner) -> None:
    import ray

    if not ray.is_initialized():
        ray.init(log_to_driver=False)
    # a task whose worker dies is run again (max_retries); the cell resumes from its checkpoint
    remote = ray.remote(num_cpus=cell_workers, max_retries=3, retry_exceptions=False)(_call)
    cpus = int(ray.cluster_resources().get("CPU", 1))
    limit = parallel or max(1, cpus // cell_workers)
    queue, running = list(todo), []
    while queue or running:
        while queue and len(running) < limit:
            running.append(remote.remote(runner, str(out.resolve()), spec, queue.pop(0),
                                         cell_workers))
        bar.set_postfix_str(f"{len(running)} running")
        done, running = ray.wait(running, num_returns=1)
        ray.get(done)
        bar.update(len(done))

