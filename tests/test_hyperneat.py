"""HyperNEAT: shipped configs, torch CPPN against neat-python, substrate, batched network, genome 5."""

from __future__ import annotations

import pickle
import random
from pathlib import Path

import neat
import numpy as np
import pytest
import torch

import swarmenv
from hyperneat.cppn import TorchCPPN
from hyperneat.genome import CoAdaptiveGenome
from hyperneat.neat_config import PRESETS, NeatConfigError, default_path, load, preset_path
from hyperneat.network import SubstrateController
from hyperneat.reference import reference_network
from hyperneat.substrate import Substrate, expressed
from swarmenv import morphologies


def evolved_genomes(config: neat.Config, n: int, seed: int, mutations: int = 30):
    """Genomes with hidden nodes and varied activations, as after some evolution."""
    config.pop_size = max(n, 2)
    pop = neat.Population(config, seed=seed)
    genomes = list(pop.population.values())[:n]
    for g in genomes:
        for _ in range(mutations):
            g.mutate(config.genome_config)
    return genomes


@pytest.mark.parametrize("coadaptive", [False, True])
@pytest.mark.parametrize("preset", PRESETS)
def test_shipped_config_states_the_values_that_matter(coadaptive: bool, preset: str):
    path = preset_path(preset, coadaptive)
    assert "initial_connection" in path.read_text()  # stated, not left to neat's silent default
    c = load(preset, coadaptive=coadaptive)
    g = c.genome_config
    hidden = 0 if preset == "paper" else 3  # the paper's minimal start; ours can read the sensor type
    assert (g.num_inputs, g.num_outputs, g.num_hidden, g.feed_forward) == (8, 2, hidden, True)
    assert g.initial_connection == "full_direct"
    if preset == "paper":  # Putter & Nitschke's rates
        assert (g.node_add_prob, g.conn_add_prob, g.conn_delete_prob) == (0.25, 0.8, 0.002)
        assert (g.weight_mutate_rate, g.weight_mutate_power, g.weight_replace_rate) == (0.8, 0.5, 0.1)
        assert g.activation_mutate_rate == 0.1
    else:  # small, heritable steps (the config's comments say why)
        assert (g.node_add_prob, g.conn_add_prob, g.conn_delete_prob) == (0.03, 0.1, 0.002)
        assert (g.weight_mutate_rate, g.weight_mutate_power, g.weight_replace_rate) == (0.8, 0.1, 0.0)
        assert (g.bias_mutate_power, g.bias_replace_rate, g.activation_mutate_rate) == (0.1, 0.0, 0.0)
    assert sorted(g.activation_options) == ["clamped", "gauss", "sin", "tanh"]
    assert c.pop_size == 150 and c.fitness_criterion == "max"
    assert c.reproduction_config.survival_threshold == 0.3
    assert (c.genome_type is CoAdaptiveGenome) == coadaptive
    if coadaptive:
        start = tuple(s.label in morphologies.catalogue.M5_START for s in morphologies.get(1).sensors)
        assert g.sensor_flags_initial == start
        assert g.sensor_flags_always_on == (10,)


def test_the_presets_differ_only_in_mutation_rates_and_the_initial_cppn():
    def values(path):
        return {k: v for line in path.read_text().splitlines() if "=" in line
                and not line.startswith("#") for k, v in [map(str.strip, line.split("=", 1))]}

    for coadaptive in (False, True):
        a, b = values(preset_path("default", coadaptive)), values(preset_path("paper", coadaptive))
        assert a.keys() == b.keys()
        assert {k for k in a if a[k] != b[k]} == {
            "node_add_prob", "conn_add_prob", "activation_mutate_rate", "bias_mutate_power",
            "bias_replace_rate", "weight_mutate_power", "weight_replace_rate",
            "compatibility_threshold", "num_hidden"}
    with pytest.raises(NeatConfigError, match="unknown neat config preset 'fast'; valid: default, paper"):
        preset_path("fast")


@pytest.mark.parametrize("coadaptive", [False, True])
def test_the_default_preset_keeps_about_ten_percent_elites(coadaptive: bool):
    """neat-python's elitism counts per species: the speciation threshold sets the share (the
    first population, with its three hidden nodes, holds 8-12 species: 11-16 % elites)."""
    for seed in (0, 1, 2):
        c = load(coadaptive=coadaptive)
        n = len(neat.Population(c, seed=seed).species.species)
        assert 0.07 <= c.reproduction_config.elitism * n / c.pop_size <= 0.17, (seed, n)
    paper = load("paper", coadaptive=coadaptive)
    n = len(neat.Population(paper, seed=0).species.species)
    assert paper.reproduction_config.elitism * n / paper.pop_size < 0.04  # why it changed


@pytest.mark.parametrize("coadaptive", [False, True])
def test_initial_hidden_nodes_are_shared_genes_that_speciation_can_group(coadaptive: bool):
    """With neat-python's own keys every genome's initial hidden nodes are new genes, so all
    are disjoint and each genome is a species of its own; ours share keys 2..4."""
    path = default_path(coadaptive)  # the shipped presets start with three hidden nodes
    c = load(path)
    assert c.genome_config.num_hidden == 3
    assert issubclass(c.genome_type, neat.DefaultGenome)
    pop = neat.Population(c, seed=0)
    assert {frozenset(g.nodes) for g in pop.population.values()} == {frozenset({0, 1, 2, 3, 4})}
    n = len(pop.species.species)
    assert 2 <= n <= 20, n  # the shipped threshold still groups them
    g = next(iter(pop.population.values()))
    g.mutate_add_node(c.genome_config)
    assert max(g.nodes) == 5  # later innovations take new keys
    stock = neat.Config(neat.DefaultGenome, neat.DefaultReproduction, neat.DefaultSpeciesSet,
                        neat.DefaultStagnation, str(path)) if not coadaptive else None
    if stock is not None:  # the failure this prevents
        keys = [frozenset(g.nodes) for g in neat.Population(stock, seed=0).population.values()]
        assert len(set(keys)) == len(keys)


def test_a_small_population_never_holds_more_species_than_it_can_fill():
    """neat-python stops a run whose species cannot each get min_species_size children; the
    capped species set merges the smallest species instead, and leaves large populations be."""
    def fitness(genomes, config):
        for _, g in genomes:
            g.fitness = random.Random(g.key).random()

    stock = load()
    stock.pop_size, stock.species_set_type = 6, neat.DefaultSpeciesSet
    with pytest.raises(RuntimeError, match="less than num_species"):
        neat.Population(stock, seed=2).run(fitness, 5)
    capped = load()
    capped.pop_size = 6
    pop = neat.Population(capped, seed=2)
    for _ in range(5):
        pop.run(fitness, 1)
        assert 1 <= len(pop.species.species) <= 3
        assert sorted(pop.species.genome_to_species) == sorted(pop.population)
        assert sum(len(s.members) for s in pop.species.species.values()) == 6
    big, plain = load(), load()
    plain.species_set_type = neat.DefaultSpeciesSet
    a, b = neat.Population(big, seed=1).species, neat.Population(plain, seed=1).species
    assert {k: sorted(s.members) for k, s in a.species.items()} == \
        {k: sorted(s.members) for k, s in b.species.items()}


def test_each_species_best_genomes_survive_unchanged():
    """The shipped elitism in action: every species' best genomes (by fitness) are in the next
    generation, with the same genes; the rest are offspring."""
    c = load()
    c.pop_size = 40
    pop = neat.Population(c, seed=3)
    before = {}

    def fitness(genomes, config):
        for key, g in genomes:
            g.fitness = (key * 7919) % 101 / 100.0  # distinct, order unrelated to the key
        before.update({key: (g.fitness, pickle.dumps((g.nodes, g.connections)))
                       for key, g in genomes})

    members = {sid: list(s.members) for sid, s in pop.species.species.items()}
    pop.run(fitness, 1)
    elites = c.reproduction_config.elitism
    assert elites >= 1
    kept = set(pop.population) & set(before)
    expected = set()
    for keys in members.values():
        expected |= set(sorted(keys, key=lambda k: -before[k][0])[:elites])
    assert expected <= kept and len(kept) <= elites * len(members)
    for key in kept:
        assert pickle.dumps((pop.population[key].nodes, pop.population[key].connections)) \
            == before[key][1]


def test_config_missing_or_unknown_keys_are_refused(tmp_path: Path):
    text = default_path().read_text()
    missing = tmp_path / "missing.ini"
    missing.write_text(text.replace("initial_connection      = full_direct\n", ""))
    with pytest.raises(NeatConfigError, match="missing: initial_connection"):
        load(missing)
    unknown = tmp_path / "unknown.ini"
    unknown.write_text(text.replace("[DefaultGenome]\n", "[DefaultGenome]\nnode_add_prop = 0.3\n"))
    with pytest.raises(NeatConfigError, match=r"unknown key\(s\) in \[DefaultGenome\]: node_add_prop"):
        load(unknown)
    wrong = tmp_path / "wrong.ini"
    wrong.write_text(text.replace("num_inputs              = 8", "num_inputs              = 4"))
    with pytest.raises(NeatConfigError, match="num_inputs = 8"):
        load(wrong)
    with pytest.raises(NeatConfigError, match="does not exist"):
        load(tmp_path / "nope.ini")
    with pytest.raises(NeatConfigError, match="CoAdaptiveGenome"):
        load(default_path(), coadaptive=True)


def test_torch_cppn_equals_neat_feed_forward_network():
    config = load()
    rng = np.random.default_rng(0)
    x = rng.uniform(-2, 2, (300, 8))
    checked_hidden = 0
    for genome in evolved_genomes(config, 12, seed=3):
        # vary aggregations too, beyond the shipped `sum`
        for node in genome.nodes.values():
            node.aggregation = random.choice(["sum", "product", "max", "min", "mean", "maxabs",
                                              "median"])
        ref = neat.nn.FeedForwardNetwork.create(genome, config)
        expected = np.array([ref.activate(list(row)) for row in x])
        got = TorchCPPN(genome, config)(torch.from_numpy(x)).numpy()
        np.testing.assert_allclose(got, expected, atol=1e-6, rtol=0)
        checked_hidden += len(genome.nodes) > 2
    assert checked_hidden >= 8  # the comparison covered genomes with hidden nodes


def test_expression_threshold_and_scaling():
    w = torch.tensor([0.0, 0.2, -0.2, 0.6, -1.0, 0.21])
    np.testing.assert_allclose(expressed(w).numpy(), [0, 0, 0, 2.5, -5.0, 0.0625], atol=1e-6)


@pytest.mark.parametrize("morph", [1, 2, 3, 4, "sectors-6-r20"])
def test_batched_substrate_equals_per_robot_reference(morph):
    config = load()
    genomes = evolved_genomes(config, 4, seed=5)
    sub = Substrate(morph)
    weights = sub.weights([TorchCPPN(g, config) for g in genomes])
    flags = np.random.default_rng(1).random((4, sub.n_inputs)) > 0.3
    ctrl = SubstrateController(weights, [0, 1, 2, 3, 1, 2], flags)
    obs = np.random.default_rng(2).random((6, 5, sub.n_inputs)).astype(np.float32)
    out = ctrl.act(obs)
    for b, gi in enumerate([0, 1, 2, 3, 1, 2]):
        net = reference_network(genomes[gi], config, sub, flags[gi])
        for r in range(5):
            np.testing.assert_allclose(out[b, r], net.activate(obs[b, r].tolist()), atol=1e-5)
    assert np.ptp(out) > 0.01  # not a constant network


def _steering_genome(config: neat.Config) -> neat.DefaultGenome:
    """weight = 3·y1·y2 (a product node), bias = 0: links to the same side excite."""
    g = evolved_genomes(config, 1, seed=0, mutations=0)[0]  # sets neat's innovation tracker
    g.connections.clear()
    for key in list(g.nodes):
        g.nodes[key].bias, g.nodes[key].response = 0.0, 1.0
        g.nodes[key].activation, g.nodes[key].aggregation = "identity", "sum"
    prod = config.genome_config.get_new_node_key(g.nodes)
    g.nodes[prod] = g.create_node(config.genome_config, prod)
    g.nodes[prod].bias, g.nodes[prod].response = 0.0, 1.0
    g.nodes[prod].activation, g.nodes[prod].aggregation = "identity", "product"
    for i, o, w in ((-2, prod, 1.0), (-5, prod, 1.0), (prod, 0, 3.0)):
        g.add_connection(config.genome_config, i, o, w, True)
    return g


def test_a_genome_can_steer_and_mirrored_inputs_swap_the_wheels():
    config = load()
    genome = _steering_genome(config)
    m = morphologies.get(2)  # mirror-symmetric layout
    sub = Substrate(m)
    ctrl = SubstrateController(sub.weights([TorchCPPN(genome, config)]), [0, 0])
    left_first = np.zeros(m.n_sensors, dtype=np.float32)
    left_first[m.index("proximity@40")] = 1.0
    mirrored = np.zeros_like(left_first)
    mirrored[m.index("proximity@-40")] = 1.0
    out = ctrl.act(np.stack([left_first, mirrored])[:, None, :])
    (l1, r1), (l2, r2) = out[0, 0], out[1, 0]
    assert abs(l1 - r1) > 0.05  # the wheels differ: the robot turns
    np.testing.assert_allclose([l1, r1], [r2, l2], atol=1e-6)  # the mirror image turns back


def test_same_type_sensors_keep_their_place_across_morphologies():
    place = {}
    for mid in (1, 2, 3, 4):
        sub = Substrate(mid)
        m = morphologies.get(mid)
        assert sub.queries.shape == (m.n_sensors ** 2 + 3 * m.n_sensors + 2, 8)
        for s, xyz in zip(m.sensors, sub.inputs, strict=True):
            place.setdefault(s.label, set()).add(tuple(np.round(xyz, 12)))
    assert all(len(v) == 1 for v in place.values())
    assert place["construction@0"] == {(0.5, 0.0, -1.0)}
    assert place["colour_ranged@0"] != place["camera@0"]  # types at one bearing differ


def test_the_champion_of_one_morphology_runs_on_every_other():
    config = load()
    genome = evolved_genomes(config, 1, seed=7)[0]
    for mid in ("1", "2", "3", "4", "sectors-3-r20"):
        m = morphologies.get(mid)
        env = swarmenv.batched_env("construction-level3", n_worlds=2, morphology=m)
        ctrl = SubstrateController(Substrate(m).weights([TorchCPPN(genome, config)]), [0, 0])
        obs = env.reset(seed=0)
        for _ in range(5):
            actions = ctrl.act(obs)
            assert actions.shape == (2, 15, 2) and np.isfinite(actions).all()
            obs, *_ = env.step(actions)


def test_coadaptive_genome_flags():
    config = load(coadaptive=True)
    gc = config.genome_config
    a, b = evolved_genomes(config, 2, seed=0, mutations=0)
    assert a.sensor_flags == list(gc.sensor_flags_initial)
    for _ in range(200):
        before = list(a.sensor_flags)
        a.mutate(gc)
        changed = [i for i in range(11) if before[i] != a.sensor_flags[i]]
        assert len(changed) == 1 and changed[0] != 10
        assert a.sensor_flags[10]
    b.sensor_flags = [not f for f in a.sensor_flags]
    b.sensor_flags[10] = True
    a.fitness, b.fitness = 1.0, 0.5
    children = []
    for k in range(40):
        c = CoAdaptiveGenome(10 + k)
        c.configure_crossover(a, b, gc)
        assert all(f in (fa, fb) for f, fa, fb in zip(c.sensor_flags, a.sensor_flags, b.sensor_flags,
                                                      strict=True))
        children.append(tuple(c.sensor_flags))
    assert len(set(children)) > 5  # picked per flag, not per parent
    assert pickle.loads(pickle.dumps(a)).sensor_flags == a.sensor_flags
