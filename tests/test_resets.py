"""Resets of every batched env: the old worlds are freed, however many there were."""

from __future__ import annotations

import pytest

import swarmenv


@pytest.mark.parametrize("env_id", ["construction-level3", "formation", "assembly", "terrain-basic"])
@pytest.mark.parametrize("n_worlds", [1, 64])
def test_resets_free_the_old_worlds(env_id: str, n_worlds: int):
    """Small batches leave their old worlds to Python's collector, large ones collect at once
    (``swarmenv.sim.batch.COLLECT_FROM``): either way no world outlives its batch."""
    import gc

    import pymunk

    def bodies() -> int:
        gc.collect()
        return sum(issubclass(type(o), pymunk.Body) for o in gc.get_objects())  # no __class__ lookups

    env = swarmenv.batched_env(env_id, n_worlds=n_worlds)
    env.reset(seed=0)
    one_batch = bodies()
    for seed in range(1, 4 if n_worlds > 1 else 8):
        env.reset(seed=seed)
    assert bodies() == one_batch
    del env
    assert bodies() < one_batch
