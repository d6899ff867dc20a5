"""Choosing the champion on held-out layouts, so that it is the best genome and not the luckiest.

A genome's training fitness is its mean over a few layouts drawn for its generation. The
maximum of that over every genome of every generation is mostly luck: at level 3 the genome
it picks scores a fraction of what it scored on its own layouts when run on new ones. Here
the best few genomes of each generation by training fitness, and a small pool of contenders
kept from earlier generations (the champion among them), are scored on that generation's
held-out layouts (never trained on, apart from the final re-evaluation's). Each genome keeps
the running mean of every held-out score it got.

Crowning on one held-out score is a winner's curse of its own: over 100 generations some
300 genomes get one, and the best of those is inflated by a few standard errors while the
champion's long mean regresses (the champions of both 100-generation level-3 runs that chose
this way scored 0.17 and 0.15 held out, 0.14 and 0.13 on new layouts). So contenders are
scored again every generation, on the same layouts as the champion, until they fall out of
the pool; a genome must be scored on ``confirm`` held-out sets before it can take the crown;
and the crown goes to the best running mean less one standard error, so that a short record
does not beat a long one by luck (crowned by the mean after four 10-layout sets, a genome
held out at 0.177 scored 0.138 on new layouts; the contender it displaced, 0.171 over 37
sets, scored 0.174).
"""

from __future__ import annotations

import copy
import math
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
    the best training fitness, as in the papers. ``pool = confirm = 1`` with ``rank = "mean"``
    is the rule of runs recorded before contenders existed (a candidate takes the crown on one
    held-out score).
    The selector is plain data and is pickled into every checkpoint, so a resumed run
    chooses exactly as an uninterrupted one.
    """

    def __init__(self, seed: int, lifetimes: int, top: int, pool: int = 1,
                 confirm: int = 1, rank: str = "mean") -> None:
        # rank: one of evolve.config.RANKS (EvolveConfig checks it)
        self.seed = seed
        self.lifetimes = lifetimes
        self.top = top
        self.pool = pool
        self.confirm = confirm
        self.rank = rank
        self.totals: dict[int, float] = {}
        """Sum of the held-out fitness of every layout each genome was scored on, by key."""
        self.squares: dict[int, float] = {}
        """Sum of the squares of the same, by key."""
        self.scored_in: dict[int, list[int]] = {}
        """The generations whose held-out layouts scored each genome."""
        self.contenders: list[neat.DefaultGenome] = []
        """Copies of the genomes scored again next generation, best running mean first (the
        champion always among them)."""
        self.found: dict[int, int] = {}
        """The generation whose training fitness each contender's copy carries (it entered then)."""
        self.champion: neat.DefaultGenome | None = None
        self.generation = -1
        """The generation in which the champion took the lead."""
        self.score = -np.inf
        """The champion's running held-out mean (its training fitness without held-out layouts)."""

    def __setstate__(self, state: dict) -> None:
        # checkpoints written before contenders existed: the old rule, which they ran under
        state.setdefault("pool", 1)
        state.setdefault("confirm", 1)
        state.setdefault("rank", "mean")
        state.setdefault("squares", {})
        champion = state.get("champion")
        state.setdefault("contenders", [champion] if champion is not None else [])
        state.setdefault("found", {champion.key: state["generation"]} if champion else {})
        self.__dict__.update(state)

    @property
    def found_in(self) -> int:
        """The generation whose training fitness the champion's copy carries."""
        return self.found.get(self.champion.key, self.generation) if self.lifetimes else \
            self.generation

    def held_out_seeds(self, generation: int) -> list[int]:
        """The held-out layouts of one generation (none without held-out lifetimes)."""
        if not self.lifetimes:
            return []
        return generation_seeds(self.seed, VALIDATION_STREAM + generation, self.lifetimes)

    def mean(self, key: int) -> float:
        """A genome's running held-out mean."""
        return self.totals[key] / (len(self.scored_in[key]) * self.lifetimes)

    def bounds(self, keys: Sequence[int]) -> dict[int, float]:
        """Each genome's running mean less one standard error: the spread of one layout's
        score, pooled over ``keys``, over the root of the layouts it was scored on."""
        n = {k: len(self.scored_in[k]) * self.lifetimes for k in keys}
        within = sum(self.squares[k] - self.totals[k] ** 2 / n[k] for k in keys)
        dof = sum(n[k] - 1 for k in keys)
        sd = math.sqrt(max(within, 0.0) / dof) if dof > 0 else 0.0
        return {k: self.mean(k) - sd / math.sqrt(n[k]) for k in keys}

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
        kept = {g.key: g for g in self.contenders}
        keys = {g.key for g in chosen}
        # a copy keeps the training fitness the genome had when it entered the pool
        pool = [kept[g.key] if g.key in kept else copy.deepcopy(g) for g in chosen]
        pool += [g for g in self.contenders if g.key not in keys]
        for g in pool:
            self.found.setdefault(g.key, generation)
        fit = evaluate(pool, self.held_out_seeds(generation))
        for g, row in zip(pool, fit, strict=True):
            self.totals[g.key] = self.totals.get(g.key, 0.0) + float(row.sum())
            self.squares[g.key] = self.squares.get(g.key, 0.0) + float(np.square(row).sum())
            self.scored_in.setdefault(g.key, []).append(generation)
        # ties go to the lower key, as everywhere; the pool keeps the best means (promising
        # genomes get scored more), the crown goes by the rank (a short record is discounted)
        by_mean = sorted(pool, key=lambda g: (-self.mean(g.key), g.key))
        need = min(self.confirm, max(len(self.scored_in[g.key]) for g in pool))
        eligible = [g for g in by_mean if len(self.scored_in[g.key]) >= need]
        if self.rank == "lcb":
            bound = self.bounds([g.key for g in pool])
            best = min(eligible, key=lambda g: (-bound[g.key], g.key))
        else:
            best = eligible[0]
        if self.champion is None or best.key != self.champion.key:
            self.champion = best
            self.generation = generation
        self.score = self.mean(best.key)
        self.contenders = [best, *[g for g in by_mean if g is not best][:self.pool - 1]]
        self.found = {g.key: self.found[g.key] for g in self.contenders}
        return max(self.mean(g.key) for g in chosen)
