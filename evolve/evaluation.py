"""Evaluating genomes: CPPNs to substrate weights, then all lifetimes of all genomes as one batch of worlds.

The batch is split into contiguous chunks run by workers: this process (one worker), local
worker processes, or Ray tasks. Each world depends only on its own seed and genome, so the
result does not depend on how the batch is split.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
import warnings
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import neat
import numpy as np

import swarmenv
from hyperneat.cppn import TorchCPPN
from hyperneat.network import SubstrateController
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


@dataclass(frozen=True)
class Job:
    """A chunk of worlds to run: everything a worker needs, as plain picklable data."""

    env_id: str
    """Registered env id."""
    morphology: Morphology
    """What the env senses."""
    env_config: dict
    """Config overrides of the env (robots, lifetime)."""
    weights: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    """Substrate weights of the genomes this chunk uses (w_ih, b_h, w_ho, b_o)."""
    flags: np.ndarray | None
    """Per-genome sensor flags ``[g, I]`` or None."""
    genome_of: np.ndarray
    """Index into ``weights`` of each world's genome."""
    seeds: list[int]
    """Layout seed of each world."""
    steps: int
    """Steps to run."""


def run_job(job: Job) -> tuple[np.ndarray, np.ndarray]:
    """Run one chunk: final fitness ``[n]`` and zone counts ``[n, 3]`` of its worlds."""
    import torch

    env = swarmenv.batched_env(job.env_id, n_worlds=len(job.seeds), morphology=job.morphology,
                               **job.env_config)
    weights = SubstrateWeights(*(torch.from_numpy(w) for w in job.weights))
    controller = SubstrateController(weights, job.genome_of, job.flags)
    obs = env.reset(seed=job.seeds)
    for _ in range(job.steps):
        obs, *_ = env.step(controller.act(obs))
    return env.fitness(), env.counts()


def _spawn_safe() -> bool:
    """Whether spawned workers can re-import ``__main__`` (not so for ``python - < script``)."""
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if path is None or os.path.exists(path):
        return True
    warnings.warn(f"worker processes cannot re-import the main module {path!r}; evaluating in "
                  "this process (run a script file, or pass workers=1)", RuntimeWarning,
                  stacklevel=3)
    return False


def _exit_with_parent() -> None:
    """End this worker as soon as the process that spawned it is gone.

    A parent killed with SIGKILL (``kill -9``, the OOM killer) runs no clean-up, and an idle
    worker would wait on its task queue forever; the parent's sentinel becomes ready when it
    dies, whatever killed it.
    """
    import threading
    from multiprocessing.connection import wait

    parent = mp.parent_process()
    if parent is None:
        return

    def watch() -> None:
        wait([parent.sentinel])
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _worker_init() -> None:
    _exit_with_parent()
    # one process per core: keep each one single-threaded
    import numba
    import torch

    numba.set_num_threads(1)
    torch.set_num_threads(1)


class Evaluator:
    """Evaluates lists of genomes on a task, in this process, in worker processes or on Ray."""

    def __init__(self, task: str, morphology: str, robots: int, steps: int, workers: int = 1,
                 backend: str = "processes", threshold: float = 0.2, max_weight: float = 5.0) -> None:
        self.env_id = f"construction-{task}"
        self.morphology = env_morphology(morphology)
        self.coadaptive = get(morphology).enabled is not None
        self.substrate = Substrate(self.morphology, threshold, max_weight)
        self.env_config = {"n_robots": robots, "lifetime": steps}
        self.steps = steps
        self.workers = max(1, workers)
        self.backend = backend
        self._pool = None
        if backend == "ray":
            try:
                import ray  # noqa: F401 - imported here only: Ray is an optional extra
            except ImportError as exc:
                raise RuntimeError("the ray backend needs Ray: pip install 'swarmenv[ray]'") from exc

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
        results = self._map(jobs)
        fitness = np.concatenate([r[0] for r in results]).reshape(g, lifetimes)
        counts = np.concatenate([r[1] for r in results]).reshape(g, lifetimes, 3)
        return fitness, counts

    def _map(self, jobs: list[Job]) -> list[tuple[np.ndarray, np.ndarray]]:
        if self.backend == "ray":
            import ray

            remote = ray.remote(run_job)
            return ray.get([remote.remote(job) for job in jobs])
        if len(jobs) == 1 or not _spawn_safe():
            return [run_job(job) for job in jobs]
        if self._pool is None:
            # spawn: torch and numba thread pools do not survive fork reliably
            self._pool = ProcessPoolExecutor(self.workers, mp.get_context("spawn"),
                                             initializer=_worker_init)
        return list(self._pool.map(run_job, jobs))

    def close(self) -> None:
        """Stop worker processes."""
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

