"""Range-and-bearing sensing of neighbours (as on e-puck/s-bot boards), over all robots of all worlds."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["range_bearing"]


def range_bearing(pos: np.ndarray, active: np.ndarray, k: int, radius: float,
                  rngs: Sequence[np.random.Generator] | None = None, range_noise: float = 0.0,
                  bearing_noise: float = 0.0):
    """The ``k`` closest active neighbours of every robot, within ``radius``.

    ``pos[B, R, 2]`` are centres, ``active[B, R]`` who takes part. Returns ``present[B, R, k]``,
    ``range[B, R, k]`` (m, centre to centre), ``bearing[B, R, k]`` (rad, world frame) and
    ``ids[B, R, k]``, closest first; absent entries read 0. Noise, if any, is multiplicative
    on ranges and additive on bearings, drawn from each world's own generator in ``rngs``.
    """
    n_worlds, n = active.shape
    dx = pos[:, None, :, 0] - pos[:, :, None, 0]  # [B, i, j]: from i to j
    dy = pos[:, None, :, 1] - pos[:, :, None, 1]
    dist = np.sqrt(dx * dx + dy * dy)
    turn = None
    if range_noise > 0 or bearing_noise > 0:
        if rngs is None or len(rngs) != n_worlds:
            raise ValueError("noisy sensing needs one random generator per world")
        turn = np.empty((n_worlds, n, n))
        for w, gen in enumerate(rngs):  # per world, so a world's noise is its own
            dist[w] *= 1.0 + range_noise * gen.standard_normal((n, n))
            turn[w] = bearing_noise * gen.standard_normal((n, n))
    dist[:, np.arange(n), np.arange(n)] = np.inf
    dist = np.where(active[:, None, :], dist, np.inf)
    k_all = min(k, n)
    # the k closest, then sorted: a full sort of every row costs more with big swarms
    order = (np.argpartition(dist, k_all - 1, axis=2)[:, :, :k_all] if k_all < n
             else np.argsort(dist, axis=2))
    r_k = np.take_along_axis(dist, order, axis=2)
    by = np.argsort(r_k, axis=2, kind="stable")
    order = np.take_along_axis(order, by, axis=2)
    r_k = np.take_along_axis(r_k, by, axis=2)
    b_k = np.arctan2(np.take_along_axis(dy, order, axis=2), np.take_along_axis(dx, order, axis=2))
    if turn is not None:
        b_k = b_k + np.take_along_axis(turn, order, axis=2)
    present = r_k <= radius
    return (present, np.where(present, r_k, 0.0), np.where(present, b_k, 0.0),
            np.where(present, order, 0))
