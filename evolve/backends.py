"""Where chunks of worlds run: this process, local worker processes or Ray actors; a worker
that dies mid-chunk has its chunk run again elsewhere.

A chunk's result depends only on the chunk (its genomes' weights and its worlds' seeds), so
running it again, on any worker, gives the same numbers.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
import warnings
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass

import numpy as np

import swarmenv
from evolve.config import BACKENDS
from swarmenv.morphologies import Morphology

__all__ = ["BACKENDS", "Job", "WorkerLost", "check_backend", "make_backend", "run_job"]

Result = tuple[np.ndarray, np.ndarray]


class WorkerLost(RuntimeError):
    """Workers died on a chunk more times than the backend retries."""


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


def run_job(job: Job) -> Result:
    """Run one chunk: final fitness ``[n]`` and zone counts ``[n, 3]`` of its worlds."""
    import torch

    from hyperneat.network import SubstrateController
    from hyperneat.substrate import SubstrateWeights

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
                  stacklevel=4)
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


def _single_threaded() -> None:
    # one worker per core: more threads each only contend (numba's prange barriers stall)
    import numba
    import torch

    numba.set_num_threads(1)
    torch.set_num_threads(1)


def _worker_init() -> None:
    _exit_with_parent()
    _single_threaded()


def _until_done(n: int, retries: int, workers: str,
                attempt: Callable[[list[int], list], None]) -> list[Result]:
    """The results of ``n`` chunks: ``attempt(todo, results)`` fills in what it can of the
    chunks still missing, at most ``retries + 1`` times, before :class:`WorkerLost`."""
    results: list[Result | None] = [None] * n
    for _ in range(retries + 1):
        todo = [i for i, r in enumerate(results) if r is None]
        if not todo:
            return results
        attempt(todo, results)
    if any(r is None for r in results):
        raise WorkerLost(f"{workers} died {retries + 1} times on the same chunks; giving up")
    return results


class InProcess:
    """Every chunk in this process, one after another."""

    workers = 1

    def __init__(self, runner: Callable[[Job], Result] = run_job) -> None:
        self.runner = runner

    def map(self, jobs: list[Job]) -> list[Result]:
        return [self.runner(job) for job in jobs]

    def close(self) -> None:
        pass


class Processes:
    """Local worker processes (spawned, single-threaded); a pool broken by a dead worker is
    replaced and the chunks it had not returned run again."""

    def __init__(self, workers: int, runner: Callable[[Job], Result] = run_job,
                 retries: int = 3) -> None:
        self.workers, self.runner, self.retries = workers, runner, retries
        self._pool: ProcessPoolExecutor | None = None
        self.restarts = 0
        """Pools replaced after a worker died."""

    def _executor(self) -> ProcessPoolExecutor:
        if self._pool is None:
            # spawn: torch and numba thread pools do not survive fork reliably
            self._pool = ProcessPoolExecutor(self.workers, mp.get_context("spawn"),
                                             initializer=_worker_init)
        return self._pool

    def map(self, jobs: list[Job]) -> list[Result]:
        if len(jobs) == 1 or not _spawn_safe():
            return [self.runner(job) for job in jobs]

        def attempt(todo: list[int], results: list) -> None:
            pool = self._executor()
            futures = {i: pool.submit(self.runner, jobs[i]) for i in todo}
            broken = False
            for i, future in futures.items():
                try:
                    results[i] = future.result()
                except BrokenProcessPool:
                    broken = True
            if broken:
                self._pool.shutdown(wait=True, cancel_futures=True)
                self._pool = None
                self.restarts += 1

        return _until_done(len(jobs), self.retries, "worker processes", attempt)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None


class _RayWorker:
    """A long-lived Ray actor: its imports, numba kernels and torch stay warm between
    generations (fresh tasks each generation paid for them again)."""

    def __init__(self) -> None:
        _single_threaded()

    def pid(self) -> int:
        return os.getpid()

    def run(self, runner: Callable[[Job], Result], job: Job) -> Result:
        return runner(job)


class Ray:
    """One actor per worker on a Ray cluster (``RAY_ADDRESS``, or a local one started here);
    a dead actor is replaced and its chunk runs again."""

    def __init__(self, workers: int, runner: Callable[[Job], Result] = run_job,
                 retries: int = 3) -> None:
        import ray

        if not ray.is_initialized():
            ray.init(log_to_driver=False)
        cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
        if workers > cpus:
            # an actor needs a CPU of its own: more than the cluster has would wait forever
            warnings.warn(f"{workers} Ray workers asked for, the cluster has {cpus} CPUs; "
                          f"using {cpus}", RuntimeWarning, stacklevel=3)
        self.workers = min(workers, cpus) if workers else cpus
        self.runner, self.retries = runner, retries
        self._remote = ray.remote(num_cpus=1)(_RayWorker)
        self.actors = [self._remote.remote() for _ in range(self.workers)]
        self.restarts = 0
        """Actors replaced after one died."""

    def map(self, jobs: list[Job]) -> list[Result]:
        import ray
        from ray.exceptions import RayActorError

        runner = ray.put(self.runner)

        def attempt(todo: list[int], results: list) -> None:
            refs = {i: self.actors[k % self.workers].run.remote(runner, jobs[i])
                    for k, i in enumerate(todo)}
            dead: set[int] = set()
            for k, (i, ref) in enumerate(refs.items()):
                try:
                    results[i] = ray.get(ref)
                except RayActorError:
                    dead.add(k % self.workers)
            for a in dead:
                ray.kill(self.actors[a])
                self.actors[a] = self._remote.remote()
                self.restarts += 1

        return _until_done(len(jobs), self.retries, "Ray actors", attempt)

    def pids(self) -> list[int]:
        """Process ids of the actors (to watch them, or to kill one in a test)."""
        import ray

        return ray.get([a.pid.remote() for a in self.actors])

    def close(self) -> None:
        import ray

        for a in self.actors:
            ray.kill(a)
        self.actors = []


def check_backend(name: str) -> None:
    """Fail early on an unknown backend (ValueError), or on ``ray`` without Ray installed."""
    if name not in BACKENDS:
        raise ValueError(f"unknown backend {name!r}; valid: {', '.join(BACKENDS)}")
    if name == "ray":
        try:
            import ray  # noqa: F401 - imported here only: Ray is an optional extra
        except ImportError as exc:
            raise RuntimeError("the ray backend needs Ray: pip install 'swarmenv[ray]'") from exc


def make_backend(name: str, workers: int, runner: Callable[[Job], Result] = run_job):
    """The backend ``name`` with ``workers`` workers (0: every core, or every CPU of the Ray
    cluster)."""
    check_backend(name)
    if name == "ray":
        return Ray(workers, runner)
    workers = workers or os.cpu_count() or 1
    return InProcess(runner) if workers == 1 else Processes(workers, runner)
