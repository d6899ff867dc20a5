"""Choosing the champion on held-out layouts, so that it is the best genome and not the luckiest.

A genome's training fitness is its mean over a few layouts drawn for its generation. The
maximum of that over every genome of every generation is mostly luck: at level 3 the genome
it picks scores a fraction of what it scored on its own layouts when run on new ones. Here
the best few genomes of each generation by training fitness are re-scored on a fixed set of
held-out layouts (never trained on, never used for the final re-evaluation), and the
champion is the genome with the best held-out score so far.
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
    """Keeps the champion of a run: the best genome on the held-out layouts.

    With ``lifetimes = 0`` there are no held-out layouts and the champion is the genome with
    the best training fitness, as in the papers. The selector is plain data and is pickled
    into every checkpoint, so a resumed run chooses exactly as an uninterrupted one.
    """

    def __init__(self, seed: int, lifetimes: int, top: int) -> None:
        self.seeds = generation_seeds(seed, VALIDATION_STREAM, lifetimes) if lifetimes else []
        self.top = top
        self.scores: dict[int, float] = {}
        """Held-out score of every genome scored so far, by key (elites come back unchanged)."""
        self.champion: neat.DefaultGenome | None = None
        self.generation = -1
        self.score = -np.inf
        """The champion's held-out score (its training fitness without held-out layouts)."""

    def update(self, genomes: Sequence[neat.DefaultGenome], generation: int,
               evaluate: Callable[[list, list[int]], np.ndarray]) -> float:
        """Consider one evaluated generation; returns its best held-out score (or training
        fitness). ``evaluate(genomes, seeds)`` gives fitness ``[G, L]``."""
        ranked = sorted(genomes, key=lambda g: (-g.fitness, g.key))
        if not self.seeds:
            best = ranked[0]
            scored = {best.key: float(best.fitness)}
        else:
            chosen = ranked[:self.top]
            new = [g for g in chosen if g.key not in self.scores]
            if new:
                fit = evaluate(new, self.seeds).mean(axis=1)
                self.scores.update({g.key: float(f) for g, f in zip(new, fit, strict=True)})
            scored = {g.key: self.scores[g.key] for g in chosen}
        key = max(scored, key=lambda k: (scored[k], -k))
        if scored[key] > self.score:
            # a copy: an elite's fitness is overwritten when it is evaluated again
            self.champion = copy.deepcopy(next(g for g in ranked if g.key == key))
            self.generation, self.score = generation, scored[key]
        return scored[key]
