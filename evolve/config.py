"""The evolution run's settings: one frozen dataclass that the CLI fills and notebooks pass in."""

from __future__ import annotations

import dataclasses
import math
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hyperneat.neat_config import PRESETS as neat_presets
from swarmenv import morphologies
from swarmenv.envs.construction.config import PRESETS

__all__ = ["BACKENDS", "LAYOUTS", "RANKS", "TASKS", "ConfigError", "EvolveConfig"]

TASKS = ("level1", "level2", "level3", "watson")
"""Construction presets a run can evolve on."""

LAYOUTS = ("new", "fixed")
"""How training layouts are drawn: new every generation, or fixed for the whole run."""

BACKENDS = ("processes", "ray")
"""Where a run's evaluations run: local worker processes or a Ray cluster."""

RANKS = ("lcb", "mean")
"""How contenders are ranked for the crown: running mean less one standard error, or the mean."""

RECORDED_BEFORE = {"validation_pool": 1, "validation_confirm": 1, "validation_rank": "mean"}
"""Settings a run directory recorded before they existed ran as these: the champion was
crowned on one held-out score (evolve.champion)."""


class ConfigError(ValueError):
    """Bad run settings: the message names the field and what is valid."""


@dataclass(frozen=True)
class EvolveConfig:
    """One HyperNEAT experiment (docs/hyperneat.md); the defaults are the paper's."""

    task: str = "level3"
    """Construction preset: level1, level2, level3 or watson."""
    morphology: str = "3"
    """Morphology evolved on: 1-5 or a catalogue name (5 co-evolves the sensors)."""
    generations: int = 40
    """Generations to evolve (the paper's 100 do no better on new layouts: experiments/RESULTS.md)."""
    population: int = 150
    """Genomes per generation (overrides the neat config's pop_size)."""
    lifetimes: int = 5
    """Lifetimes (random layouts, shared by all genomes of a generation) per genome."""
    steps: int | None = None
    """Steps per lifetime; None takes the task preset's lifetime (1000 for the levels, 120 watson)."""
    robots: int | None = None
    """Robots per team; None takes the task preset's (15 for the levels, 30 watson)."""
    layouts: str = "new"
    """'new': new random layouts every generation; 'fixed': the same ones all run (the papers')."""
    validation_lifetimes: int = 10
    """Held-out layouts a generation the champion is chosen on; 0 takes the best training fitness."""
    validation_top: int = 3
    """Best genomes of a generation (by training fitness) scored on its held-out layouts."""
    validation_pool: int = 6
    """Contenders (the champion among them) kept and scored again on every generation's held-out layouts."""
    validation_confirm: int = 3
    """Held-out sets (generations) a genome must be scored on before it can become the champion."""
    validation_rank: str = "lcb"
    """The crown goes to the best 'lcb' (running held-out mean less one standard error) or 'mean'."""
    race_top: int = 0
    """Best genomes of a generation (by their first score) re-scored on race_lifetimes more layouts
    before breeding, so the ranking that picks elites and parents is less luck; 0: no racing."""
    race_lifetimes: int = 10
    """Extra training layouts each raced genome runs (the same for all raced genomes)."""
    carry_fitness: bool = False
    """An elite (a genome kept unchanged) scores its mean over all the layouts it ran, not the last 5."""
    seed: int = 0
    """Seed of everything random in the run."""
    workers: int = 0
    """Evaluation worker processes; 0 uses every core, 1 evaluates in this process."""
    backend: str = "processes"
    """'processes' (local worker processes) or 'ray' (a Ray cluster, `pip install .[ray]`)."""
    neat_config: str | None = None
    """A neat-python config file, or a shipped preset ('default', 'paper'); None is 'default'."""
    threshold: float = 0.2
    """CPPN expression threshold: links with |w| below it are absent."""
    max_weight: float = 1.5
    """Largest substrate weight (the spec's 5.0 saturates the steepened sigmoid; docs/hyperneat.md)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "morphology", str(self.morphology))
        if self.task not in TASKS:
            raise ConfigError(f"unknown task {self.task!r}; valid: {', '.join(TASKS)}")
        preset = PRESETS[self.task]
        if self.steps is None:
            object.__setattr__(self, "steps", preset.lifetime)
        if self.robots is None:
            object.__setattr__(self, "robots", preset.n_robots)
        try:
            morphologies.get(self.morphology)
        except (ValueError, TypeError) as exc:
            raise ConfigError(str(exc)) from exc
        for name in ("generations", "population", "lifetimes", "steps", "robots",
                     "validation_pool", "validation_confirm"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ConfigError(f"{name} must be a positive integer, got {value!r}")
        if self.validation_rank not in RANKS:
            raise ConfigError(f"unknown validation_rank {self.validation_rank!r}; valid: "
                              f"{', '.join(RANKS)}")
        if self.layouts not in LAYOUTS:
            raise ConfigError(f"unknown layouts {self.layouts!r}; valid: {', '.join(LAYOUTS)}")
        for name in ("validation_lifetimes", "validation_top", "race_top", "race_lifetimes"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise ConfigError(f"{name} must be an integer >= 0, got {value!r}")
        for name in ("threshold", "max_weight"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                raise ConfigError(f"{name} must be a number, got {value!r}")
        if not 0 <= self.threshold < 1:
            raise ConfigError(f"threshold must be in [0, 1) (CPPN outputs lie in [-1, 1]), "
                              f"got {self.threshold}")
        if self.max_weight <= 0:
            raise ConfigError(f"max_weight must be positive, got {self.max_weight}")
        if not isinstance(self.carry_fitness, bool):
            raise ConfigError(f"carry_fitness must be true or false, got {self.carry_fitness!r}")
        if self.race_top and not self.race_lifetimes:
            raise ConfigError("race_lifetimes must be at least 1 when race_top > 0")
        if self.race_top > self.population:
            raise ConfigError(f"race_top ({self.race_top}) cannot exceed the population "
                              f"({self.population})")
        if self.validation_lifetimes and not self.validation_top:
            raise ConfigError("validation_top must be at least 1 when validation_lifetimes > 0")
        if not isinstance(self.workers, int) or self.workers < 0:
            raise ConfigError(f"workers must be an integer >= 0, got {self.workers!r}")
        if self.population < 2:
            raise ConfigError("population must hold at least 2 genomes")
        if self.backend not in BACKENDS:
            raise ConfigError(f"unknown backend {self.backend!r}; valid: {', '.join(BACKENDS)}")
        if self.neat_config is not None and self.neat_config not in neat_presets \
                and not Path(self.neat_config).is_file():
            raise ConfigError(f"neat config {self.neat_config} does not exist")

    @property
    def coadaptive(self) -> bool:
        """Whether the sensors co-evolve (morphology 5)."""
        return self.morphology == "5"

    @property
    def n_workers(self) -> int:
        """Worker processes actually used."""
        return self.workers or os.cpu_count() or 1

    @classmethod
    def field_names(cls) -> list[str]:
        """Every valid setting."""
        return [f.name for f in dataclasses.fields(cls)]

    @classmethod
    def from_dict(cls, values: dict[str, Any], recorded: bool = False) -> EvolveConfig:
        """Settings from a mapping; unknown keys are errors that list the valid ones.

        ``recorded``: the settings a run directory recorded. Its neat config file may since
        have moved (the directory copied to a cluster); the run reads its own copy,
        ``neat.ini``, so the name is kept as recorded and not checked.
        """
        unknown = sorted(set(values) - set(cls.field_names()))
        if unknown:
            raise ConfigError(f"unknown setting(s) {', '.join(unknown)}; valid: "
                              f"{', '.join(cls.field_names())}")
        if recorded:
            # what runs recorded before a setting existed ran under
            values = {**RECORDED_BEFORE, **values}
        name = values.get("neat_config")
        if recorded and name is not None and name not in neat_presets and not Path(name).is_file():
            config = cls(**{**values, "neat_config": None})
            object.__setattr__(config, "neat_config", name)
            return config
        return cls(**values)

    def to_toml(self) -> str:
        """The settings as TOML (``config.toml`` of a run directory)."""
        lines = ["# swarmenv HyperNEAT run settings (evolve.EvolveConfig)"]
        for name, value in dataclasses.asdict(self).items():
            if value is None:
                continue
            if isinstance(value, bool):
                text = "true" if value else "false"
            elif isinstance(value, (int, float)):
                text = repr(value)
            else:
                text = '"' + str(value).replace("\\", "\\\\").replace('"', '\\"') + '"'
            lines.append(f"{name} = {text}")
        return "\n".join(lines) + "\n"

    @classmethod
    def from_toml(cls, path: str | Path, recorded: bool = False) -> EvolveConfig:
        """Settings read back from a ``config.toml`` (``recorded``: see :meth:`from_dict`)."""
        with open(path, "rb") as f:
            return cls.from_dict(tomllib.load(f), recorded)
