"""Points near each other, found with a k-d tree, and distances with ``np.linalg.norm``'s bits."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["distance", "near_pairs"]


def distance(rel: np.ndarray) -> np.ndarray:
    """Lengths ``[...]`` of offsets ``[..., 2]``: ``np.linalg.norm(rel, axis=-1)``'s own
    arithmetic, without its overhead, so the same bits."""
    return np.sqrt(rel[..., 0] * rel[..., 0] + rel[..., 1] * rel[..., 1])


def near_pairs(a: np.ndarray, b: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray]:
    """Indices ``(i, j)`` of every pair with ``|a[i] − b[j]| <= reach`` (and perhaps a few a
    hair farther: callers test the pairs exactly), in no particular order. ``a[N, 2]``,
    ``b[M, 2]``; the work grows with N + M and the pairs found, not N × M."""
    found = cKDTree(a).sparse_distance_matrix(cKDTree(b), reach * (1 + 1e-9) + 1e-12,
                                              output_type="ndarray")
    return found["i"].astype(np.intp), found["j"].astype(np.intp)
