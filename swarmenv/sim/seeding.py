"""Per-world seeds: how one ``reset(seed)`` call seeds every world of a batch, for every env."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["reset_seeds", "world_seeds"]


def world_seeds(seed: int | Sequence[int] | None, n: int,
                rng: np.random.Generator) -> list[int]:
    """Per-world layout seeds: a list is used as is, an int is spread, None draws from ``rng``."""
    if seed is None:
        return [int(s) for s in rng.integers(0, 2**63 - 1, size=n)]
    if isinstance(seed, (int, np.integer)):
        return [int(s) for s in np.random.SeedSequence(int(seed)).generate_state(n, np.uint64)
                .astype(np.int64) & (2**63 - 1)]
    seeds = [int(s) for s in seed]
    if len(seeds) != n:
        raise ValueError(f"got {len(seeds)} seeds for {n} worlds; pass one seed per world")
    return seeds


def reset_seeds(seed: int | Sequence[int] | None, n: int,
                rng: np.random.Generator) -> tuple[list[int], np.random.Generator]:
    """The worlds' seeds for a reset and the stream later unseeded resets draw from: an int
    seed restarts that stream, a list leaves it alone, None continues it."""
    if isinstance(seed, (int, np.integer)):
        rng = np.random.default_rng(int(seed))
    elif seed is not None:
        seed = list(seed)
    return world_seeds(seed, n, rng), rng
