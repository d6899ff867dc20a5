"""Choosing the champion on held-out layouts, and the layouts evolution trains on."""

from __future__ import annotations

import dataclasses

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


def test_a_challenger_must_be_confirmed_on_more_held_out_layouts_before_it_is_crowned():
    g = _genomes(6)
    held_out = HeldOut({g[0].key: 0.2, g[1].key: 0.1})
    sel = ChampionSelector(seed=0, lifetimes=4, top=2, pool=3, confirm=2)

    def generation(n: int, best: tuple[int, int]) -> None:
        for i, genome in enumerate(g):
            genome.fitness = 0.9 - 0.1 * i if i in best else 0.0
        sel.update(g, n, held_out)

    generation(0, (0, 1))  # nobody has two sets yet: the best single score leads
    assert sel.champion.key == g[0].key and [c.key for c in sel.contenders] == [g[0].key, g[1].key]
    # g[2] is lucky on its first held-out set, but one set does not crown it
    held_out.scores.update({g[2].key: 0.5, g[3].key: 0.05})
    generation(1, (2, 3))
    assert held_out.asked[-4:] == [g[2].key, g[3].key, g[0].key, g[1].key]
    assert sel.champion.key == g[0].key and sel.score == pytest.approx(0.2)
    assert [c.key for c in sel.contenders] == [g[0].key, g[2].key, g[1].key]  # g[3] dropped
    # the contenders are scored again on new layouts, g[3] is not; g[2] regresses to 0.4 and,
    # confirmed, takes the crown; its copy keeps the training fitness of generation 1
    held_out.scores.update({g[2].key: 0.3, g[4].key: 0.0, g[5].key: 0.0})
    generation(2, (4, 5))
    assert held_out.asked[-5:] == [g[4].key, g[5].key, g[0].key, g[2].key, g[1].key]
    assert sel.champion.key == g[2].key and sel.score == pytest.approx(0.4)
    assert sel.generation == 2 and sel.found_in == 1
    assert sel.champion.fitness == pytest.approx(0.7) and g[2].fitness == 0.0
    assert sel.scored_in[g[2].key] == [1, 2] and sel.scored_in[g[3].key] == [1]
    assert len(sel.contenders) == 3 and sel.contenders[0] is sel.champion


class Spread(HeldOut):
    """Held-out scores that vary from layout to layout by ±0.1 about each genome's mean."""

    def __call__(self, genomes, seeds) -> np.ndarray:
        self.asked.extend(g.key for g in genomes)
        wobble = 0.1 * np.where(np.arange(len(seeds)) % 2, 1.0, -1.0)
        return np.array([self.scores[g.key] + wobble for g in genomes])


@pytest.mark.parametrize("rank", ["lcb", "mean"])
def test_a_short_record_does_not_beat_a_long_one_by_a_standard_error(rank):
    g = _genomes(3)
    held_out = Spread({g[0].key: 0.2, g[1].key: 0.22, g[2].key: 0.0})
    sel = ChampionSelector(seed=0, lifetimes=4, top=1, pool=2, confirm=1, rank=rank)

    def generation(n: int, best: int) -> None:
        for i, genome in enumerate(g):
            genome.fitness = 1.0 if i == best else 0.0
        sel.update(g, n, held_out)

    for n in range(4):
        generation(n, 0)  # g[0]: 16 layouts, mean 0.2
    generation(4, 1)  # g[1]: 4 layouts, mean 0.22
    bound = sel.bounds([g[0].key, g[1].key])
    sd = np.sqrt((20 + 4) * 0.01 / (19 + 3))  # within-genome spread, pooled over both
    assert bound[g[0].key] == pytest.approx(0.2 - sd / np.sqrt(20))
    assert bound[g[1].key] == pytest.approx(0.22 - sd / 2)
    # by the mean the newcomer takes the crown at once; by the bound it must show more
    assert sel.champion.key == (g[0].key if rank == "lcb" else g[1].key)
    assert sel.score == pytest.approx(sel.mean(sel.champion.key))
    generation(5, 2)  # both are contenders, scored again: g[1] now has 8 layouts
    assert sel.champion.key == g[1].key and sel.generation == (5 if rank == "lcb" else 4)


def test_runs_recorded_before_contenders_resume_under_their_old_rule():
    g = _genomes(4)
    for genome, f in zip(g, (0.5, 0.4, 0.1, 0.0), strict=True):
        genome.fitness = f
    sel = ChampionSelector(seed=0, lifetimes=2, top=2)
    sel.update(g, 0, HeldOut({g[0].key: 0.1, g[1].key: 0.2}))
    state = dict(sel.__dict__)
    for name in ("pool", "confirm", "rank", "squares", "contenders", "found"):
        del state[name]  # what a checkpoint of the old selector held
    old = ChampionSelector.__new__(ChampionSelector)
    old.__setstate__(state)
    assert (old.pool, old.confirm, old.rank, old.found_in) == (1, 1, "mean", 0)
    assert [c.key for c in old.contenders] == [g[1].key]
    recorded = {k: v for k, v in dataclasses.asdict(evolve.EvolveConfig()).items()
                if k not in ("validation_pool", "validation_confirm", "validation_rank", "steps",
                             "robots", "neat_config")}
    config = evolve.EvolveConfig.from_dict(recorded, recorded=True)
    assert (config.validation_pool, config.validation_confirm, config.validation_rank) == \
        (1, 1, "mean")
    fresh = evolve.EvolveConfig.from_dict(recorded)
    assert (fresh.validation_pool, fresh.validation_confirm, fresh.validation_rank) == \
        (6, 3, "lcb")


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
