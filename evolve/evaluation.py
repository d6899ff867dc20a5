"""Evaluating genomes: CPPNs to substrate weights, then all lifetimes of all genomes as one batch of worlds.

The batch is split into contiguous chunks run by a backend (``evolve.backends``): this
process, local worker processes, or Ray actors. Each world depends only on its own seed and
genome, so the result does not depend on how the batch is split or where a chunk runs.
"""

from __future__ import annotations

import neat
import numpy as np

from evolve.backends import Job, check_backend, make_backend, run_job
from hyperneat.cppn import TorchCPPN
from hyperneat.substrate import Substrate, SubstrateWeights
from swarmenv.morphologies import Morphology, get

__all__ = ["Evaluator", "Job", "champion_flags", "env_morphology", "generation_seeds", "run_job"]


def env_morphology(morphology: str | Morphology) -> Morphology:
    """What the env senses: morphology 5 reads all of morphology 1's sensors (its genomes'
    flags then silence the ones switched off)."""
    m = get(morphology)
    return m.with_flags([True] * len(m)) if m.enabled is not None else m


def champion_flags(genome: neat.DefaultGenome, morphology: str | Morphology) -> np.ndarray | None:
    """Sensor flags ``[1, I]`` for running ``genome`` on ``morphology``: none unless it is
    co-adaptive (morphology 5); then the genome's own flags, or the morphology's start flags
    for a genome evolved without any."""
    m = get(morphology)
    if m.enabled is None:
        return None
    own = getattr(genome, "sensor_flags", None)
    return np.array([own if own else m.flags], dtype=bool)


def generation_seeds(seed: int, generation: int, lifetimes: int) -> list[int]:
    """Layout seeds of one generation's lifetimes: shared by its genomes, new each generation."""
    state = np.random.SeedSequence([seed, generation]).generate_state(lifetimes, np.uint64)
    return [int(s) & (2**63 - 1) for s in state]


class Evaluator:
    """Evaluates lists of genomes on a task, in this process, in worker processes or on Ray.

    ``workers`` is the number of worker processes (or Ray actors); 0 means every core here,
    or every CPU of the Ray cluster.
    """

    def __init__(self, task: str, morphology: str, robots: int, steps: int, workers: int = 1,
                 backend: str = "processes", threshold: float = 0.2, max_weight: float = 1.5) -> None:
        self.env_id = f"construction-{task}"
        self.morphology = env_morphology(morphology)
        self.coadaptive = get(morphology).enabled is not None
        self.substrate = Substrate(self.morphology, threshold, max_weight)
        self.env_config = {"n_robots": robots, "lifetime": steps}
        self.steps = steps
        check_backend(backend)
        self.requested_workers = workers
        self.backend = backend
        self.runner = run_job
        """What runs a chunk in a worker (replaced only to inject faults in tests)."""
        self._backend = None

    @property
    def pool(self):
        """The backend that runs the chunks, started on first use (Ray starts here)."""
        if self._backend is None:
            self._backend = make_backend(self.backend, self.requested_workers, self.runner)
        return self._backend

    @property
    def workers(self) -> int:
        """Chunks a batch is split into: one per worker."""
        return self.pool.workers

    def weights(self, genomes: list[neat.DefaultGenome], config: neat.Config) -> SubstrateWeights:
        """Substrate weights ``[G, ...]`` of the genomes."""
        return self.substrate.weights([TorchCPPN(g, config) for g in genomes])

    def flags(self, genomes: list[neat.DefaultGenome]) -> np.ndarray | None:
        """Sensor flags ``[G, I]`` of co-adaptive genomes, else None."""
        if not self.coadaptive:
            return None
        return np.array([g.sensor_flags for g in genomes], dtype=bool)

    def evaluate(self, genomes: list[neat.DefaultGenome], config: neat.Config,
                 seeds: list[int]) -> tuple[np.ndarray, np.ndarray]:
        """Each genome on every seed's layout: fitness ``[G, L]`` and counts ``[G, L, 3]``."""
        w = self.weights(genomes, config)
        return self.evaluate_weights(w, self.flags(genomes), seeds)

    def evaluate_weights(self, w: SubstrateWeights, flags: np.ndarray | None,
                         seeds: list[int]) -> tuple[np.ndarray, np.ndarray]:
        """Like :meth:`evaluate`, from substrate weights."""
        g, lifetimes = w.w_ih.shape[0], len(seeds)
        genome_of = np.repeat(np.arange(g), lifetimes)
        all_seeds = list(seeds) * g
        arrays = tuple(t.numpy() for t in (w.w_ih, w.b_h, w.w_ho, w.b_o))
        jobs = []
        for chunk in np.array_split(np.arange(g * lifetimes), min(self.workers, g * lifetimes)):
            used, local = np.unique(genome_of[chunk], return_inverse=True)
            jobs.append(Job(self.env_id, self.morphology, self.env_config,
                            tuple(a[used] for a in arrays),
                            None if flags is None else flags[used], local,
                            [all_seeds[i] for i in chunk], self.steps))
        results = self.pool.map(jobs)
        fitness = np.concatenate([r[0] for r in results]).reshape(g, lifetimes)
        counts = np.concatenate([r[1] for r in results]).reshape(g, lifetimes, 3)
        return fitness, counts

    def close(self) -> None:
        """Stop worker processes (or Ray actors)."""
        if self._backend is not None:
            self._backend.close()
            self._backend = None

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

