"""Checkpoints of a neat-python population that resume to exactly the uninterrupted run.

neat-python 2.0's own Checkpointer writes after reproduction and its restore re-evaluates
that generation, and pickling its genome config advances the live node-id counter. Here a
checkpoint is taken between generations: the population about to be evaluated, the
species, every id and innovation counter and Python's ``random`` state; restoring it and
evaluating gives what the uninterrupted run gives, because evaluation itself is a pure
function of the genomes and the generation's layout seeds.
"""

from __future__ import annotations

import itertools
import pickle
import random
from pathlib import Path
from typing import Any

import neat

from evolve.results import atomic_write

__all__ = ["latest", "restore", "save"]

_FORMAT = 2  # 2: the champion selector (held-out layouts) joined the state


def _peek(counter: itertools.count | None) -> tuple[int | None, itertools.count | None]:
    """The next value of a counter, and a fresh counter that still yields it."""
    if counter is None:
        return None, None
    value = next(counter)
    return value, itertools.count(value)


def save(path: Path, pop: neat.Population, extra: dict[str, Any]) -> Path:
    """Write the state between generations (atomically)."""
    gc = pop.config.genome_config
    node_next, gc.node_indexer = _peek(gc.node_indexer)
    genome_next, pop.reproduction.genome_indexer = _peek(pop.reproduction.genome_indexer)
    species_next, pop.species.indexer = _peek(pop.species.indexer)
    state = {
        "format": _FORMAT,
        "generation": pop.generation,
        "population": pop.population,
        "species": {k: v for k, v in pop.species.__dict__.items()
                    if k not in ("reporters", "indexer")},
        "ancestors": pop.reproduction.ancestors,
        "innovation_tracker": pop.reproduction.innovation_tracker,
        "best_genome": pop.best_genome,
        "node_next": node_next,
        "genome_next": genome_next,
        "species_next": species_next,
        "random": random.getstate(),
        "extra": extra,
    }
    return atomic_write(path, pickle.dumps(state))


def restore(path: Path, config: neat.Config) -> tuple[neat.Population, dict[str, Any]]:
    """A population (with ``random`` reseeded) to carry on from a checkpoint."""
    with open(path, "rb") as f:
        state = pickle.load(f)
    if state.get("format") != _FORMAT:
        raise ValueError(f"{path} is not a checkpoint of this version")
    pop = neat.Population(config, initial_state=(state["population"], config.species_set_type(
        config.species_set_config, neat.reporting.ReporterSet()), state["generation"]))
    pop.species.__dict__.update(state["species"])
    pop.species.indexer = itertools.count(state["species_next"])
    pop.reproduction.ancestors = state["ancestors"]
    pop.reproduction.innovation_tracker = state["innovation_tracker"]
    pop.reproduction.genome_indexer = itertools.count(state["genome_next"])
    gc = config.genome_config
    gc.innovation_tracker = state["innovation_tracker"]
    gc.node_indexer = None if state["node_next"] is None else itertools.count(state["node_next"])
    pop.best_genome = state["best_genome"]
    random.setstate(state["random"])
    return pop, state["extra"]


def latest(directory: Path) -> Path | None:
    """The newest checkpoint in a run's ``checkpoints/``, if any."""
    files = sorted(directory.glob("generation-*.pkl"))
    return files[-1] if files else None
