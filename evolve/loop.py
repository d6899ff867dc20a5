"""The evolution loop and the Python API: ``run(config) -> Run``, ``load_run(dir)``, resuming."""

from __future__ import annotations

import dataclasses
import pickle
import random
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

import neat
import numpy as np
from tqdm.auto import tqdm

from evolve import checkpoint
from evolve.champion import ChampionSelector
from evolve.config import ConfigError, EvolveConfig
from evolve.evaluation import Evaluator, generation_seeds
from evolve.results import atomic_write, plot_fitness, read_stats, write_champion, write_stats
from hyperneat.neat_config import PRESETS as neat_presets
from hyperneat.neat_config import NeatConfigError, load, preset_path

__all__ = ["Run", "RunDirError", "default_run_dir", "load_run", "run", "training_seeds"]


class RunDirError(ValueError):
    """A directory that is not a run directory (or cannot become one)."""


@dataclass
class Run:
    """A run directory and what it holds."""

    path: Path
    """The run directory."""
    config: EvolveConfig
    """Its settings (``config.toml``)."""
    neat_config: neat.Config = field(repr=False)
    """The neat config it used (``neat.ini``)."""
    champion: neat.DefaultGenome | None = field(default=None, repr=False)
    """The fittest genome found (``champion.pkl``)."""

    @property
    def stats(self):
        """``stats.csv`` as a pandas DataFrame, one row a generation."""
        return read_stats(self.path / "stats.csv")


def default_run_dir(config: EvolveConfig) -> Path:
    """``runs/<task>-m<M>-s<seed>-<time>``."""
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{config.task}-m{config.morphology}-s{config.seed}-{stamp}"


def load_run(path: str | Path) -> Run:
    """Open a run directory written by :func:`run`."""
    path = Path(path)
    if not (path / "config.toml").is_file() or not (path / "neat.ini").is_file():
        raise RunDirError(f"{path} is not a run directory (it needs config.toml and neat.ini)")
    config = EvolveConfig.from_toml(path / "config.toml", recorded=True)
    neat_config = load(path / "neat.ini", coadaptive=config.coadaptive)
    champion = None
    if (path / "champion.pkl").is_file():
        with open(path / "champion.pkl", "rb") as f:
            champion = pickle.load(f)
    return Run(path, config, neat_config, champion)


def _neat_config(config: EvolveConfig, path: Path) -> neat.Config:
    neat_config = load(path, coadaptive=config.coadaptive)
    neat_config.pop_size = config.population
    return neat_config


def run(config: EvolveConfig | None = None, run_dir: str | Path | None = None, *,
        resume: bool = False, generations: int | None = None, progress: bool = True,
        workers: int | None = None, backend: str | None = None) -> Run:
    """Evolve (or, with ``resume``, carry on evolving) and return the finished run.

    Resuming takes the settings from the run directory; ``generations`` may extend them, and
    ``workers`` and ``backend`` say where it runs now (a laptop's run carried on on a
    cluster): neither changes the result.

    The run directory gets ``config.toml``, ``neat.ini``, ``stats.csv``, ``champion.pkl``,
    ``champion.json``, ``checkpoints/`` and ``fitness.png``; every file is written
    atomically, and a checkpoint after each generation lets a killed run resume to the same
    result as an uninterrupted one.
    """
    if resume:
        if run_dir is None:
            raise RunDirError("resuming needs the run directory")
        path = Path(run_dir)
        config, neat_path = load_run(path).config, path / "neat.ini"
        now = {k: v for k, v in (("generations", generations), ("workers", workers),
                                 ("backend", backend)) if v is not None}
        if any(getattr(config, k) != v for k, v in now.items()):
            # extend (or cap) it, or run it elsewhere; recorded as what ran last
            config = EvolveConfig.from_dict({**dataclasses.asdict(config), **now}, recorded=True)
            atomic_write(path / "config.toml", config.to_toml())
    else:
        if config is None:
            raise ConfigError("a new run needs an EvolveConfig")
        path = Path(run_dir) if run_dir is not None else default_run_dir(config)
        if (path / "config.toml").exists():
            raise RunDirError(f"{path} already holds a run; resume it with --resume {path}")
        source = Path(config.neat_config) if config.neat_config else None
        if config.neat_config in (None, *neat_presets):
            source = preset_path(config.neat_config or "default", config.coadaptive)
        try:
            neat_config = load(source, coadaptive=config.coadaptive)
        except NeatConfigError as exc:
            raise ConfigError(str(exc)) from exc
        path.mkdir(parents=True, exist_ok=True)
        neat_path = path / "neat.ini"
        atomic_write(neat_path, source.read_text())
        atomic_write(path / "config.toml", config.to_toml())
    neat_config = _neat_config(config, neat_path)
    ckpt_dir = path / "checkpoints"
    ckpt_dir.mkdir(exist_ok=True)
    last = checkpoint.latest(ckpt_dir) if resume else None
    if last is not None:
        pop, extra = checkpoint.restore(last, neat_config)
        rows, selector = extra["rows"], extra["selector"]
        carried = extra.get("carried", {})
    else:
        pop = neat.Population(neat_config, seed=config.seed)
        rows = []
        selector = ChampionSelector(config.seed, config.validation_lifetimes, config.validation_top,
                                    config.validation_pool, config.validation_confirm,
                                    config.validation_rank)
        carried = {}
    # key -> (sum of training fitness over its lifetimes, lifetimes), for carry_fitness
    with Evaluator(config.task, config.morphology, config.robots, config.steps, config.workers,
                   config.backend, config.threshold, config.max_weight) as evaluator:
        bar = tqdm(total=config.generations, initial=pop.generation, unit="gen",
                   desc=f"{config.task} m{config.morphology}", disable=not progress)
        while pop.generation < config.generations:
            gen = pop.generation
            t0 = time.perf_counter()
            seeds = training_seeds(config, gen)
            evaluated: list[neat.DefaultGenome] = []

            def fitness_function(genomes, neat_cfg, seeds=seeds, evaluated=evaluated, gen=gen):
                with _evolution_random_kept():
                    fit, _ = evaluator.evaluate([g for _, g in genomes], neat_cfg, seeds)
                    rows = list(fit)
                    if config.race_top:
                        rows = _race(rows, genomes, config, gen,
                                     lambda gs, s: evaluator.evaluate(gs, neat_cfg, s)[0])
                for (_, g), row in zip(genomes, rows, strict=True):
                    g.fitness = float(row.mean())  # the bits of fit.mean(axis=1) (checked)
                if config.carry_fitness:
                    _carry(carried, genomes, rows)
                evaluated.extend(g for _, g in genomes)

            n_species = len(pop.species.species)
            pop.run(fitness_function, 1)  # evaluate, then reproduce and speciate
            values = np.array([g.fitness for g in evaluated])
            with _evolution_random_kept():
                held_out = selector.update(
                    evaluated, gen, lambda gs, s: evaluator.evaluate(gs, neat_config, s)[0])
            rows.append({"generation": gen, "best_fitness": float(values.max()),
                         "mean_fitness": float(values.mean()), "std_fitness": float(values.std()),
                         "validation_best": held_out, "champion_validation": selector.score,
                         "n_species": n_species, "seconds": round(time.perf_counter() - t0, 3)})
            write_stats(path / "stats.csv", rows)
            write_champion(path, selector.champion, neat_config, generation=selector.generation,
                           found=selector.found_in,
                           task=config.task, morphology=config.morphology,
                           validation_fitness=selector.score if selector.lifetimes else None)
            checkpoint.save(ckpt_dir / f"generation-{pop.generation:05d}.pkl", pop,
                            {"rows": rows, "selector": selector, "carried": carried})
            _prune(ckpt_dir)
            bar.set_postfix(best=f"{rows[-1]['best_fitness']:.3f}",
                            mean=f"{rows[-1]['mean_fitness']:.3f}",
                            champion=f"{selector.score:.3f}")
            bar.update(1)
        bar.close()
    if rows:
        plot_fitness(rows, path / "fitness.png",
                     title=f"{config.task}, morphology {config.morphology}, seed {config.seed}")
    return load_run(path)


RACE_STREAM = 3_000_000
"""Racing layouts come from this 'generation' of the run's seed, plus the generation."""


def race_seeds(config: EvolveConfig, generation: int) -> list[int]:
    """The extra layouts the raced genomes of one generation run (training layouts too)."""
    return generation_seeds(config.seed, RACE_STREAM + generation, config.race_lifetimes)


def _race(rows: list[np.ndarray], genomes, config: EvolveConfig, generation: int,
          evaluate) -> list[np.ndarray]:
    """Re-score the ``race_top`` best genomes on more layouts; their rows grow by those.

    Among the better half of a late population two 5-layout scores of the same genomes barely
    agree (rank correlation 0.23 at level 3), so elites and parents were chosen mostly by luck.
    The best few by the first score run more layouts; their means regress toward what they
    are worth before neat-python ranks them. Ties go to the lower key, as everywhere.
    """
    first = np.array([row.mean() for row in rows])
    keys = np.array([key for key, _ in genomes])
    top = np.lexsort((keys, -first))[:config.race_top]
    extra = evaluate([genomes[i][1] for i in top], race_seeds(config, generation))
    rows = list(rows)
    for i, more in zip(top, extra, strict=True):
        rows[i] = np.concatenate([rows[i], more])
    return rows


def _carry(carried: dict[int, tuple[float, int]], genomes, fit) -> None:
    """Give each genome its mean training fitness over every generation it ran in.

    Elites come back unchanged under their keys, and a new 5-layout score of theirs is as
    noisy as the one that made them elites; the mean over all their layouts lets a lucky one
    regress and a good one keep its place. Keys not in this generation are dropped: a genome
    that left the population does not come back. ``fit`` holds one row of lifetimes a genome
    (raced genomes have longer rows).
    """
    now = {}
    for (key, g), row in zip(genomes, fit, strict=True):
        total, n = carried.get(key, (0.0, 0))
        total, n = total + float(row.sum()), n + row.size
        now[key] = (total, n)
        g.fitness = total / n
    carried.clear()
    carried.update(now)


def training_seeds(config: EvolveConfig, generation: int) -> list[int]:
    """Layout seeds of one generation's lifetimes: new each generation, or with
    ``layouts = "fixed"`` generation 0's for the whole run."""
    return generation_seeds(config.seed, 0 if config.layouts == "fixed" else generation,
                            config.lifetimes)


@contextmanager
def _evolution_random_kept() -> Iterator[None]:
    """Leave Python's global ``random`` as it was: neat-python breeds from it, and whatever a
    backend or library draws from it (Ray does) must not change the run."""
    state = random.getstate()
    try:
        yield
    finally:
        random.setstate(state)


def _prune(directory: Path, keep: int = 2) -> None:
    """Keep the newest checkpoints only: each holds the whole state."""
    for old in sorted(directory.glob("generation-*.pkl"))[:-keep]:
        old.unlink(missing_ok=True)

