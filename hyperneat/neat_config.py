"""Loading neat-python config files strictly: every key stated, unknown keys refused."""

from __future__ import annotations

import configparser
from importlib import resources
from pathlib import Path

import neat
from neat.genes import DefaultConnectionGene, DefaultNodeGene

from hyperneat.genome import CoAdaptiveGenome, CPPNGenome
from hyperneat.species import CappedSpeciesSet

__all__ = ["CPPN_INPUTS", "PRESETS", "NeatConfigError", "default_path", "load", "preset_path"]

CPPN_INPUTS = ("x1", "y1", "z1", "x2", "y2", "z2", "delta", "angle")
"""The CPPN's inputs, in order; its outputs are (weight, bias)."""

_GENOME_KEYS = ("num_inputs", "num_outputs", "num_hidden", "feed_forward",
                "compatibility_disjoint_coefficient", "compatibility_weight_coefficient",
                "conn_add_prob", "conn_delete_prob", "node_add_prob", "node_delete_prob",
                "single_structural_mutation", "structural_mutation_surer", "initial_connection")
_SECTIONS = {
    "NEAT": ("pop_size", "fitness_criterion", "fitness_threshold", "reset_on_extinction",
             "no_fitness_termination"),
    "DefaultSpeciesSet": ("compatibility_threshold",),
    "DefaultStagnation": ("species_fitness_func", "max_stagnation", "species_elitism"),
    "DefaultReproduction": ("elitism", "survival_threshold", "min_species_size"),
}
_OPTIONAL = {"NEAT": ("seed",)}


class NeatConfigError(ValueError):
    """A neat config file that is missing, malformed, incomplete or has unknown keys."""


PRESETS = ("default", "paper")
"""Shipped configs by name: ``default`` (small, heritable mutations: the one that learns on new
layouts) and ``paper`` (Putter & Nitschke's mutation rates, kept for comparison)."""


def preset_path(name: str = "default", coadaptive: bool = False) -> Path:
    """The shipped config of a preset: ``cppn[-m5][-paper].ini``."""
    if name not in PRESETS:
        raise NeatConfigError(f"unknown neat config preset {name!r}; valid: {', '.join(PRESETS)} "
                              "(or a config file's path)")
    stem = "cppn-m5" if coadaptive else "cppn"
    suffix = "" if name == "default" else f"-{name}"
    return Path(str(resources.files("hyperneat") / "configs" / f"{stem}{suffix}.ini"))


def default_path(coadaptive: bool = False) -> Path:
    """The shipped default config: ``cppn.ini``, or ``cppn-m5.ini`` for morphology 5."""
    return preset_path("default", coadaptive)


def _genome_keys(genome_type: type) -> set[str]:
    keys = set(_GENOME_KEYS)
    for gene in (DefaultNodeGene, DefaultConnectionGene):
        keys |= {p.name for p in gene.get_config_params()}
    if genome_type is CoAdaptiveGenome:
        keys |= set(CoAdaptiveGenome.EXTRA_KEYS)
    return keys


def load(path: str | Path | None = None, coadaptive: bool | None = None) -> neat.Config:
    """Load a neat config: a file, or a shipped preset by name (:data:`PRESETS`).

    The genome type follows the file's section (``DefaultGenome`` or ``CoAdaptiveGenome``).
    ``coadaptive`` picks the shipped file when ``path`` is None or a preset name, and when
    given with a path, insists on that genome type.
    """
    if path is None or str(path) in PRESETS:
        path = preset_path("default" if path is None else str(path), bool(coadaptive))
    path = Path(path)
    if not path.is_file():
        raise NeatConfigError(f"neat config {path} does not exist")
    parser = configparser.ConfigParser()
    try:
        parser.read(path)
    except configparser.Error as exc:
        raise NeatConfigError(f"neat config {path} is malformed: {exc}".splitlines()[0]) from exc
    genome_sections = [s for s in ("DefaultGenome", "CoAdaptiveGenome") if parser.has_section(s)]
    if len(genome_sections) != 1:
        raise NeatConfigError(f"neat config {path} needs exactly one of [DefaultGenome] or "
                              f"[CoAdaptiveGenome], found {genome_sections or 'none'}")
    genome_type = CoAdaptiveGenome if genome_sections[0] == "CoAdaptiveGenome" else neat.DefaultGenome
    if coadaptive is not None and (genome_type is CoAdaptiveGenome) != coadaptive:
        want = "CoAdaptiveGenome" if coadaptive else "DefaultGenome"
        raise NeatConfigError(f"neat config {path} has [{genome_sections[0]}]; this run needs [{want}]")
    wanted = {**{k: set(v) for k, v in _SECTIONS.items()}, genome_sections[0]: _genome_keys(genome_type)}
    for section, keys in wanted.items():
        if not parser.has_section(section):
            raise NeatConfigError(f"neat config {path} has no [{section}] section")
        present = set(parser.options(section))
        missing = sorted(keys - present)
        unknown = sorted(present - keys - set(_OPTIONAL.get(section, ())))
        if missing:
            raise NeatConfigError(f"neat config {path}: [{section}] must state every key; "
                                  f"missing: {', '.join(missing)}")
        if unknown:
            raise NeatConfigError(f"neat config {path}: unknown key(s) in [{section}]: "
                                  f"{', '.join(unknown)}; valid: {', '.join(sorted(keys))}")
    try:
        config = neat.Config(genome_type, neat.DefaultReproduction, neat.DefaultSpeciesSet,
                             neat.DefaultStagnation, str(path))
    except Exception as exc:  # neat raises bare Exception/RuntimeError for bad values
        raise NeatConfigError(f"neat config {path} is invalid: {exc}") from exc
    # parsed from [DefaultSpeciesSet] like the genome below; only small populations differ
    config.species_set_type = CappedSpeciesSet
    if genome_type is neat.DefaultGenome:
        # neat.Config reads the section named after the genome class, so parse [DefaultGenome]
        # with it and then breed CPPNGenome, which only changes how new genomes are keyed
        config.genome_type = CPPNGenome
    g = config.genome_config
    if g.num_inputs != len(CPPN_INPUTS) or g.num_outputs != 2 or not g.feed_forward:
        raise NeatConfigError(f"neat config {path}: a HyperNEAT CPPN needs num_inputs = 8 "
                              f"({' '.join(CPPN_INPUTS)}), num_outputs = 2 (weight, bias) and "
                              "feed_forward = True")
    if config.fitness_criterion != "max":
        raise NeatConfigError(f"neat config {path}: fitness_criterion must be max "
                              "(min is broken in neat-python 2.0)")
    return config
