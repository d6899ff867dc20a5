"""The Ray backend on a real local cluster gives the same evaluation as local processes."""

from __future__ import annotations

import numpy as np
import pytest

ray = pytest.importorskip("ray")

from evolve.evaluation import Evaluator, generation_seeds  # noqa: E402
from hyperneat.neat_config import load  # noqa: E402
from tests.test_hyperneat import evolved_genomes  # noqa: E402


@pytest.fixture(scope="module")
def cluster():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_ray_evaluation_equals_in_process_evaluation(cluster):
    config = load()
    genomes = evolved_genomes(config, 4, seed=11)
    seeds = generation_seeds(3, 0, 2)
    with Evaluator("level1", "3", 15, 120, workers=2, backend="ray") as ev:
        on_ray, counts_ray = ev.evaluate(genomes, config, seeds)
    with Evaluator("level1", "3", 15, 120, workers=1) as ev:
        local, counts = ev.evaluate(genomes, config, seeds)
    np.testing.assert_array_equal(on_ray, local)
    np.testing.assert_array_equal(counts_ray, counts)
    assert on_ray.shape == (4, 2)
