"""Choosing the champion on held-out layouts, so that it is the best genome and not the luckiest.

A genome's training fitness is its mean over a few layouts drawn for its generation. The
maximum of that over every genome of every generation is mostly luck: at level 3 the genome
it picks scores a fraction of what it scored on its own layouts when run on new ones. Here
the best few genomes of each generation by training fitness, and the champion so far, are
scored on that generation's held-out layouts (never trained on, apart from the final
re-evaluation's). Each genome keeps the running mean of every held-out score it got, and the
champion is the candidate with the best running mean. Because the champion is scored again
every generation on new layouts, a lucky estimate regresses instead of becoming a bar that
better genomes of later generations cannot clear.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence

import neat
import numpy as np

from evolve.evaluation import generation_seeds

__all__ = ["VALIDATION_STREAM", "ChampionSelector"]

VALIDATION_STREAM = 2_000_000
"""Held-out layouts come from this 'generation' of the run's seed (training uses 0, 1, ...;
re-evaluation uses :data:`evolve.reevaluate.REEVALUATION_STREAM`)."""


class ChampionSelector:
    """Keeps the champion of a run: the best genome on held-out layouts.

    With ``lifetimes = 0`` there are no held-out layouts and the champion is the genome with
    the best training fitness, as in the papers. The selector is plain data and is pickled
    into every checkpoint, so a resumed run chooses exactly as an uninterrupted one.
    """

    def __init__(self, seed: int, lifetimes: int, top: int) -> None:
        self.seed = seed
        self.lifetimes = lifetimes
        self.top = top
        self.totals: dict[int, float] = {}
        """Sum of the held-out fitness of every layout each genome was scored on, by key."""
        self.scored_in: dict[int, list[int]] = {}
        """The generations whose held-out layouts scored each genome."""
        self.champion: neat.DefaultGenome | None = None
        self.generation = -1
        """The generation in which the champion took the lead."""
        self.score = -np.inf
        """The champion's running held-out mean (its training fitness without held-out layouts)."""

    def held_out_seeds(self, generation: int) -> list[int]:
        """The held-out layouts of one generation (none without held-out lifetimes)."""
        if not self.lifetimes:
            return []
        return generation_seeds(self.seed, VALIDATION_STREAM + generation, self.lifetimes)

    def mean(self, key: int) -> float:
        """A genome's running held-out mean."""
        return self.totals[key] / (len(self.scored_in[key]) * self.lifetimes)

    def update(self, genomes: Sequence[neat.DefaultGenome], generation: int,
               evaluate: Callable[[list, list[int]], np.ndarray]) -> float:
        """Consider one evaluated generation; returns the best running held-out mean of its
        candidates (or its best training fitness). ``evaluate(genomes, seeds)`` gives fitness
        ``[G, L]``."""
        ranked = sorted(genomes, key=lambda g: (-g.fitness, g.key))
        if not self.lifetimes:
            best = ranked[0]
            if best.fitness > self.score:
                # a copy: an elite's fitness is overwritten when it is evaluated again
                self.champion = copy.deepcopy(best)
                self.generation, self.score = generation, float(best.fitness)
            return float(best.fitness)
        chosen = ranked[:self.top]
        pool = list(chosen)
        if self.champion is not None and self.champion.key not in {g.key for g in chosen}:
            pool.append(self.champion)
        fit = evaluate(pool, self.held_out_seeds(generation))
        for g, row in zip(pool, fit, strict=True):
            self.totals[g.key] = self.totals.get(g.key, 0.0) + float(row.sum())
            self.scored_in.setdefault(g.key, []).append(generation)
        key = max((g.key for g in pool), key=lambda k: (self.mean(k), -k))
        if self.champion is None or key != self.champion.key:
            self.champion = copy.deepcopy(next(g for g in pool if g.key == key))
            self.generation = generation
        self.score = self.mean(key)
        return max(self.mean(g.key) for g in chosen)
