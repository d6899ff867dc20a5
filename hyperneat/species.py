"""Speciation that never makes more species than the population can give their minimum size."""

from __future__ import annotations

import neat
from neat.species import GenomeDistanceCache

__all__ = ["CappedSpeciesSet"]


class CappedSpeciesSet(neat.DefaultSpeciesSet):
    """A ``DefaultSpeciesSet`` that merges species while there are more than
    ``pop_size // min_species_size`` of them.

    neat-python's reproduction gives every species at least ``min_species_size`` children and
    stops the run with "population size N is less than num_species * min_species_size" where
    it cannot. Small populations (a quick trial, a test) hit that as soon as speciation finds a
    few distant genomes; CPPNs with initial hidden nodes start more diverse, so sooner. While
    there are too many species, the one with the fewest members (the lowest id on a tie) joins
    the species whose representative is closest to its own. Where the cap holds, nothing
    differs from ``DefaultSpeciesSet``: a population of 150 would need 76 species.
    """

    def speciate(self, config, population, generation):
        super().speciate(config, population, generation)
        cap = max(1, config.pop_size // config.reproduction_config.min_species_size)
        if len(self.species) <= cap:
            return
        distances = GenomeDistanceCache(config.genome_config)
        while len(self.species) > cap:
            sid = min(self.species, key=lambda s: (len(self.species[s].members), s))
            gone = self.species.pop(sid)
            into = min(sorted(self.species), key=lambda s: distances(self.species[s].representative,
                                                                     gone.representative))
            self.species[into].members.update(gone.members)
            for gid in gone.members:
                self.genome_to_species[gid] = into
