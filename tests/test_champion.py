"""Choosing the champion on held-out layouts, and the layouts evolution trains on."""

from __future__ import annotations

import neat
import numpy as np
import pytest

import evolve
from evolve.champion import VALIDATION_STREAM, ChampionSelector
from evolve.evaluation import generation_seeds
from evolve.loop import training_seeds
from evolve.reevaluate import REEVALUATION_STREAM
from hyperneat.neat_config import load


def _genomes(n: int) -> list[neat.DefaultGenome]:
    config = load()
    config.pop_size = n
    return sorted(neat.Population(config, seed=1).population.values(), key=lambda g: g.key)


class HeldOut:
    """Held-out scores by genome key; counts what it is asked to score."""

    def __init__(self, scores: dict[int, float]) -> None:
        self.scores, self.asked = scores, []

    def __call__(self, genomes, seeds) -> np.ndarray:
        self.asked.extend(g.key for g in genomes)
        return np.array([[self.scores[g.key]] * len(seeds) for g in genomes])


def test_the_luckiest_training_score_does_not_make_the_champion():
    g = _genomes(6)
    for genome, f in zip(g, (0.9, 0.5, 0.4, 0.1, 0.0, 0.0), strict=True):
        genome.fitness = f  # g[0] was lucky on its five layouts
    held_out = HeldOut({g[0].key: 0.05, g[1].key: 0.30, g[2].key: 0.20})
    sel = ChampionSelector(seed=0, lifetimes=4, top=3)
    assert sel.update(g, 0, held_out) == 0.30
    assert sel.champion.key == g[1].key and sel.score == 0.30 and sel.generation == 0
    assert sorted(held_out.asked) == sorted(x.key for x in g[:3])  # only the best 3 by training
    # the champion is a copy: its fitness is the one it had when chosen
    assert sel.champion.fitness == 0.5 and sel.champion is not g[1]


def test_a_lucky_champion_regresses_and_loses_the_lead():
    g = _genomes(6)
    for genome, f in zip(g, (0.9, 0.5, 0.4, 0.1, 0.0, 0.0), strict=True):
        genome.fitness = f
    held_out = HeldOut({g[0].key: 0.05, g[1].key: 0.30, g[2].key: 0.20})
    sel = ChampionSelector(seed=0, lifetimes=4, top=3)
    sel.update(g, 0, held_out)
    # generation 1: the champion g[1] has dropped out of the best 3 by training, but it is
    # scored again on new layouts, and its lucky 0.30 regresses to (0.30 + 0.10) / 2
    for genome, f in zip(g, (0.0, 0.1, 0.9, 0.8, 0.7, 0.0), strict=True):
        genome.fitness = f
    held_out.scores.update({g[1].key: 0.10, g[2].key: 0.22, g[3].key: 0.18, g[4].key: 0.12})
    best = sel.update(g, 1, held_out)
    assert held_out.asked[-4:] == [g[2].key, g[3].key, g[4].key, g[1].key]
    assert sel.mean(g[1].key) == pytest.approx(0.20) and sel.mean(g[2].key) == pytest.approx(0.21)
    assert sel.champion.key == g[2].key and sel.generation == 1 and best == pytest.approx(0.21)
    assert sel.scored_in[g[2].key] == [0, 1] and sel.scored_in[g[3].key] == [1]
    # every generation's held-out layouts are new
    assert sel.held_out_seeds(0) != sel.held_out_seeds(1)
    assert sel.held_out_seeds(0) == generation_seeds(0, VALIDATION_STREAM, 4)


def test_without_held_out_layouts_the_best_training_score_wins():
    g = _genomes(4)
    for genome, f in zip(g, (0.1, 0.7, 0.3, 0.2), strict=True):
        genome.fitness = f
    sel = ChampionSelector(seed=0, lifetimes=0, top=3)

    def never(genomes, seeds):
        raise AssertionError("nothing is held out")

    assert sel.update(g, 0, never) == 0.7 and sel.champion.key == g[1].key


def test_layout_streams_are_apart_and_fixed_layouts_stay_fixed():
    sel = ChampionSelector(0, 20, 3)
    held_out = {s for gen in range(10) for s in sel.held_out_seeds(gen)}
    assert len(held_out) == 200
    new = evolve.EvolveConfig(generations=10)
    fixed = evolve.EvolveConfig(generations=10, layouts="fixed")
    trained = {s for gen in range(10) for s in training_seeds(new, gen)}
    assert len(trained) == 50  # new layouts every generation
    assert not held_out & trained
    assert not held_out & set(generation_seeds(0, REEVALUATION_STREAM, 20))
    assert all(training_seeds(fixed, gen) == training_seeds(new, 0) for gen in range(10))
    assert 'layouts = "fixed"' in fixed.to_toml()
