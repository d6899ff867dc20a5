"""Ray on a real local cluster: the evaluation and evolution of local processes; dead actors replaced."""

from __future__ import annotations

import numpy as np
import pytest

ray = pytest.importorskip("ray")

from evolve.evaluation import Evaluator, generation_seeds  # noqa: E402
from hyperneat.neat_config import load  # noqa: E402
from tests.test_evolve import stats_without_seconds  # noqa: E402
from tests.test_hyperneat import evolved_genomes  # noqa: E402


def test_evolution_on_ray_equals_one_process_and_resumes_identically(tmp_path):
    """Ray is started by the run itself, as a user's run starts it (``ray.init`` reseeds
    Python's ``random``, which neat-python breeds from), stopped after generation 1, then
    resumed on a fresh Ray: the same stats and champion as one process."""
    import dataclasses

    import pandas as pd

    import evolve

    config = evolve.EvolveConfig(task="level1", morphology="3", generations=3, population=12,
                                 lifetimes=2, steps=60, validation_lifetimes=4, workers=1)
    local = evolve.run(config, tmp_path / "local", progress=False)
    ray.shutdown()
    try:
        cut = evolve.run(dataclasses.replace(config, backend="ray", workers=2, generations=2),
                         tmp_path / "ray", progress=False)
        assert ray.is_initialized() and len(cut.stats) == 2
        ray.shutdown()
        on_ray = evolve.run(run_dir=cut.path, resume=True, generations=3, progress=False)
    finally:
        ray.shutdown()
    pd.testing.assert_frame_equal(stats_without_seconds(local.path), stats_without_seconds(on_ray.path))
    for name in ("champion.json", "champion.pkl"):
        assert (local.path / name).read_bytes() == (on_ray.path / name).read_bytes(), name


@pytest.fixture(scope="module")
def cluster():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_ray_evaluation_equals_local_even_when_an_actor_dies_mid_generation(cluster, tmp_path):
    from tests.test_backends import DieOnce

    config = load()
    genomes = evolved_genomes(config, 4, seed=5)
    seeds = generation_seeds(7, 0, 2)
    with Evaluator("level1", "3", 15, 60, workers=1) as ev:
        expected, counts = ev.evaluate(genomes, config, seeds)
    with Evaluator("level1", "3", 15, 60, workers=2, backend="ray") as ev:
        ev.runner = DieOnce(tmp_path / "died")
        pids = ev.pool.pids()
        fitness, counts_ray = ev.evaluate(genomes, config, seeds)
        assert (tmp_path / "died").exists() and ev.pool.restarts == 1
        assert len(set(ev.pool.pids()) - set(pids)) == 1  # one actor replaced
    np.testing.assert_array_equal(fitness, expected)
    np.testing.assert_array_equal(counts_ray, counts)
    with pytest.warns(RuntimeWarning, match="3 Ray workers asked for, the cluster has 2 CPUs"):
        with Evaluator("level1", "3", 15, 60, workers=3, backend="ray") as ev:
            assert ev.workers == 2  # a third actor would never be scheduled


class DieMidCell:
    """A cell runner whose first call on one cell evolves one generation of it and then kills
    its worker (as ``kill -9`` would): the injected fault. Every other call runs the cell."""

    def __init__(self, marker, victim: str) -> None:
        self.marker, self.victim = marker, victim

    def __call__(self, out, spec, cell, workers=1):
        import dataclasses
        import os
        from pathlib import Path

        import evolve
        from evolve.sweep import run_cell

        if cell.name == self.victim:
            try:
                os.close(os.open(self.marker, os.O_CREAT | os.O_EXCL))
            except FileExistsError:
                pass
            else:
                evolve.run(dataclasses.replace(spec.config(cell, workers), generations=1),
                           Path(out) / "cells" / cell.name, progress=False)
                os._exit(1)
        return run_cell(out, spec, cell, workers)


def test_a_sweep_on_ray_equals_the_local_sweep_even_when_a_worker_dies_mid_cell(cluster,
                                                                                tmp_path):
    import pandas as pd

    import evolve

    grid = dict(tasks=["level1"], morphologies=["1", "3"], seeds=[0],
                reevaluation_lifetimes=3, progress=False, generations=2, population=6,
                lifetimes=1, steps=30, validation_lifetimes=2)
    local = evolve.sweep(tmp_path / "local", parallel=1, **grid)
    marker = tmp_path / "died"
    on_ray = evolve.sweep(tmp_path / "ray", backend="ray",
                          runner=DieMidCell(marker, "level1-m3-s0"), **grid)
    assert marker.exists()  # the fault happened, and the cell was run again
    evolve.matrix(local)
    evolve.matrix(on_ray)
    for cell in sorted((local / "cells").iterdir()):
        pd.testing.assert_frame_equal(stats_without_seconds(cell),
                                      stats_without_seconds(on_ray / "cells" / cell.name))
    assert (local / "matrix.csv").read_text() == (on_ray / "matrix.csv").read_text()
    assert (local / "matrix.json").read_text() == (on_ray / "matrix.json").read_text()
