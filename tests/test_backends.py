"""Backends: a worker process that dies mid-generation has its chunks re-run, with the same result."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from evolve.backends import Job, Processes, WorkerLost, make_backend, run_job
from evolve.evaluation import Evaluator, generation_seeds
from hyperneat.neat_config import load
from tests.test_hyperneat import evolved_genomes


class DieOnce:
    """A chunk runner whose first call anywhere kills its worker (as ``kill -9`` would): the
    injected fault. Later calls run the chunk."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __call__(self, job: Job):
        try:
            fd = os.open(self.marker, os.O_CREAT | os.O_EXCL)  # exactly one caller wins
        except FileExistsError:
            return run_job(job)
        os.close(fd)
        os._exit(1)


class AlwaysDie:
    def __call__(self, job: Job):
        os._exit(1)


@pytest.fixture(scope="module")
def batch():
    config = load()
    return config, evolved_genomes(config, 4, seed=5), generation_seeds(7, 0, 2)


@pytest.fixture(scope="module")
def expected(batch):
    config, genomes, seeds = batch
    with Evaluator("level1", "3", 15, 60, workers=1) as ev:
        return ev.evaluate(genomes, config, seeds)


def test_a_dead_worker_process_has_its_chunks_re_run_with_the_same_result(batch, expected,
                                                                          tmp_path: Path):
    config, genomes, seeds = batch
    with Evaluator("level1", "3", 15, 60, workers=2) as ev:
        ev.runner = DieOnce(tmp_path / "died")
        fitness, counts = ev.evaluate(genomes, config, seeds)
        assert (tmp_path / "died").exists() and ev.pool.restarts == 1
        np.testing.assert_array_equal(fitness, expected[0])
        np.testing.assert_array_equal(counts, expected[1])
        again = ev.evaluate(genomes, config, seeds)  # the replaced pool goes on working
        np.testing.assert_array_equal(again[0], expected[0])


def test_workers_that_always_die_end_in_a_clear_error(batch):
    config, genomes, seeds = batch
    with Evaluator("level1", "3", 15, 60, workers=2) as ev:
        ev._backend = Processes(2, AlwaysDie(), retries=1)  # 3 by default; 1 is as telling
        with pytest.raises(WorkerLost, match="died 2 times on the same chunks"):
            ev.evaluate(genomes, config, seeds)
        assert ev.pool.restarts == 2


def test_backends_by_name():
    assert make_backend("processes", 1).workers == 1
    assert make_backend("processes", 3).workers == 3
    assert make_backend("processes", 0).workers == (os.cpu_count() or 1)
    with pytest.raises(ValueError, match="unknown backend 'dask'; valid: processes, ray"):
        make_backend("dask", 2)
    with pytest.raises(ValueError, match="unknown backend 'dask'"):
        Evaluator("level1", "3", 15, 60, backend="dask")
