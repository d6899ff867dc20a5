"""The CPPN genomes: initial hidden nodes shared across the population, and morphology 5's sensor flags."""

from __future__ import annotations

import random
from itertools import count

import neat
from neat.genome import DefaultGenomeConfig

__all__ = ["CPPNGenome", "CoAdaptiveGenome"]


def _flags(text: str, name: str) -> tuple[bool, ...]:
    try:
        values = [int(v) for v in text.split()]
    except ValueError as exc:
        raise ValueError(f"{name} must be 0/1 values separated by spaces, got {text!r}") from exc
    if not values or any(v not in (0, 1) for v in values):
        raise ValueError(f"{name} must be 0/1 values separated by spaces, got {text!r}")
    return tuple(bool(v) for v in values)


class CPPNGenome(neat.DefaultGenome):
    """A ``DefaultGenome`` whose ``num_hidden`` initial hidden nodes have the same keys in every
    genome of the first population.

    neat-python draws each new genome's hidden-node keys from one global counter, so with
    ``num_hidden = 3`` genome 1 gets nodes 2-4, genome 2 nodes 5-7, and so on: no two genomes
    share a hidden gene, every one is disjoint, and speciation puts each genome in a species of
    its own. Here they all get ``num_outputs .. num_outputs + num_hidden - 1``, homologous genes
    that crossover can align; nodes added later by mutation take keys above them.
    """

    def configure_new(self, config):
        first_free = config.num_outputs + config.num_hidden
        pending = next(config.node_indexer) if config.node_indexer is not None else first_free
        config.node_indexer = count(config.num_outputs)
        super().configure_new(config)
        config.node_indexer = count(max(pending, first_free))


class CoAdaptiveGenome(CPPNGenome):
    """A ``DefaultGenome`` that also carries ``sensor_flags``, one per sensor of morphology 1.

    New genomes start from ``sensor_flags_initial``; a child takes each flag from one of its
    parents at random, then every mutation flips one flag chosen uniformly among those not
    listed in ``sensor_flags_always_on``. A sensor whose flag is off reads 0.
    """

    EXTRA_KEYS = ("sensor_flags_initial", "sensor_flags_always_on")

    @classmethod
    def parse_config(cls, param_dict):
        extra = {k: param_dict.pop(k, None) for k in cls.EXTRA_KEYS}
        missing = [k for k, v in extra.items() if v is None]
        if missing:
            raise ValueError(f"[{cls.__name__}] needs {', '.join(missing)}")
        config = super().parse_config(param_dict)
        config.sensor_flags_initial = _flags(extra["sensor_flags_initial"], "sensor_flags_initial")
        n = len(config.sensor_flags_initial)
        try:
            always = tuple(int(v) for v in extra["sensor_flags_always_on"].split())
        except ValueError as exc:
            raise ValueError("sensor_flags_always_on must be sensor indices") from exc
        if any(not 0 <= i < n for i in always):
            raise ValueError(f"sensor_flags_always_on indices must be in 0..{n - 1}, got {always}")
        config.sensor_flags_always_on = always
        config.sensor_flags_flippable = tuple(i for i in range(n) if i not in always)
        return config

    @classmethod
    def write_config(cls, f, config: DefaultGenomeConfig) -> None:
        f.write("sensor_flags_initial = "
                + " ".join(str(int(v)) for v in config.sensor_flags_initial) + "\n")
        f.write("sensor_flags_always_on = "
                + " ".join(str(i) for i in config.sensor_flags_always_on) + "\n")
        super().write_config(f, config)

    def __init__(self, key):
        super().__init__(key)
        self.sensor_flags: list[bool] = []

    def configure_new(self, config):
        super().configure_new(config)
        self.sensor_flags = self._forced(list(config.sensor_flags_initial), config)

    def configure_crossover(self, genome1, genome2, config):
        super().configure_crossover(genome1, genome2, config)
        self.sensor_flags = self._forced(
            [a if random.random() < 0.5 else b
             for a, b in zip(genome1.sensor_flags, genome2.sensor_flags, strict=True)], config)

    def mutate(self, config):
        super().mutate(config)
        if config.sensor_flags_flippable:
            i = random.choice(config.sensor_flags_flippable)
            self.sensor_flags[i] = not self.sensor_flags[i]

    @staticmethod
    def _forced(flags: list[bool], config) -> list[bool]:
        for i in config.sensor_flags_always_on:
            flags[i] = True
        return flags

    def __str__(self) -> str:
        flags = "".join("1" if f else "0" for f in self.sensor_flags)
        return f"{super().__str__()}\nSensor flags: {flags}"
