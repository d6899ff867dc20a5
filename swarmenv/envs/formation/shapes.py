"""Formation shapes and their quality metrics (docs/formations.md), as array maths over worlds."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["CHAINS", "LATTICE_ANGLE", "angle_error", "chain_error", "chain_layout", "chain_match",
           "chain_place", "nn_error", "pairwise"]

CHAINS = ("line", "column", "wedge", "diamond")
LATTICE_ANGLE = {"triangle": 60.0, "square": 90.0}


def chain_place(formation: str, arm: np.ndarray, depth: np.ndarray, n: int | np.ndarray,
                spacing: float) -> np.ndarray:
    """Places ``[..., 2]`` relative to the conductor of the robot at ``depth`` on ``arm``
    (0 the conductor, 1 the left arm, 2 the right) of an ``n``-robot chain formation.

    The formation heads along +x. Line: side by side to the conductor's right (one arm);
    column: one behind the other (one arm); wedge: a V behind the conductor; diamond: the
    two arms open out for the first half of their length and close in for the rest (the
    arms never meet, so nobody shares the rear place).
    """
    arm, depth = np.asarray(arm), np.asarray(depth).astype(float)
    out = np.zeros((*np.broadcast(arm, depth, np.asarray(n)).shape, 2))
    if formation == "line":
        out[..., 1] = -depth * spacing
    elif formation == "column":
        out[..., 0] = -depth * spacing
    elif formation in ("wedge", "diamond"):
        a = spacing / math.sqrt(2.0)
        side = np.where(arm == 2, -1.0, 1.0)
        lateral = depth
        if formation == "diamond":
            turn = (np.asarray(n) // 2) // 2 + 1  # half the longest arm, rounded up
            lateral = np.where(depth <= turn, depth, 2 * turn - depth)
        out[..., 0] = -depth * a
        out[..., 1] = side * lateral * a
    else:
        raise ValueError(f"{formation!r} is not a chain formation; chains: {', '.join(CHAINS)}")
    return out


def chain_layout(formation: str, n: int, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """(arm[n], place[n, 2]): the canonical ``n``-robot formation relative to its conductor,
    the left arm one longer than the right when they cannot be equal."""
    i = np.arange(n)
    if formation in ("wedge", "diamond"):
        arm = np.where(i == 0, 0, np.where(i % 2 == 1, 1, 2))
        depth = (i + 1) // 2
    else:
        arm, depth = np.where(i == 0, 0, 1), i
    return arm, chain_place(formation, arm, depth, n, spacing)


def pairwise(pos: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Distances between active robots ``[B, R, R]``; inf to oneself and to inactive robots
    (the metrics take it precomputed, so one step computes it once)."""
    dx = pos[:, :, None, 0] - pos[:, None, :, 0]
    dy = pos[:, :, None, 1] - pos[:, None, :, 1]
    d = np.sqrt(dx * dx + dy * dy)
    d = np.where(active[:, :, None] & active[:, None, :], d, np.inf)
    n = pos.shape[1]
    d[:, np.arange(n), np.arange(n)] = np.inf
    return d


def nn_error(pos: np.ndarray, active: np.ndarray, spacing: float,
             d: np.ndarray | None = None) -> np.ndarray:
    """Mean relative error of each active robot's nearest-neighbour distance against R ``[B]``."""
    d = (pairwise(pos, active) if d is None else d).min(axis=2)
    err = np.abs(d - spacing) / spacing
    err = np.where(active & np.isfinite(d), err, np.nan)
    return np.nan_to_num(np.nanmean(err, axis=1), nan=0.0) if err.size else np.zeros(len(pos))


def angle_error(pos: np.ndarray, active: np.ndarray, spacing: float, base: float,
                k: int = 8, d: np.ndarray | None = None) -> np.ndarray:
    """Mean deviation (degrees) of the angles between a robot's close neighbours (within
    1.2·R, at most its ``k`` nearest) from multiples of ``base`` (60° triangular, 90° square)
    ``[B]``."""
    d = pairwise(pos, active) if d is None else d
    k = min(k, pos.shape[1] - 1)
    if k < 2:
        return np.zeros(len(pos))
    near = np.argpartition(d, k - 1, axis=2)[:, :, :k]  # [B, i, k]
    dk = np.take_along_axis(d, near, axis=2)
    close = dk < 1.2 * spacing
    other = pos[np.arange(len(pos))[:, None, None], near]  # [B, i, k, 2]
    diff = other - pos[:, :, None, :]
    bearing = np.degrees(np.arctan2(diff[..., 1], diff[..., 0]))  # [B, i, k]
    rel = bearing[..., :, None] - bearing[..., None, :]  # [B, i, k, k]
    dev = np.mod(rel, base)
    dev = np.minimum(dev, base - dev)
    pair = close[..., :, None] & close[..., None, :] & ~np.eye(k, dtype=bool)
    count = pair.sum(axis=(1, 2, 3))
    return np.where(count > 0, np.where(pair, dev, 0.0).sum(axis=(1, 2, 3)) / np.maximum(count, 1),
                    0.0)


def chain_match(pos: np.ndarray, active: np.ndarray, formation: str,
                spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Shape error of chain formations, mean and worst ``([B], [B])``: the distances of the
    active robots from the places of the canonical formation of as many robots (and, for
    wedges and diamonds, its mirror image, with the longer arm on the right), over R, at
    the best match; the worst is that of the farthest robot.

    Roles are assigned during the run, so robots are matched to places by the assignment
    and translation with the least squared distances. Every robot gets a place, so the best
    translation of any assignment is the one that aligns the centroids, and the squared
    distance of an assignment of centred points is a constant minus the sum of the
    matched dot products: one linear assignment on ``-p·s`` finds the joint optimum.
    """
    from scipy.optimize import linear_sum_assignment

    mean, worst = np.zeros(len(pos)), np.zeros(len(pos))
    for b in range(len(pos)):
        p = pos[b, active[b]]
        if len(p) < 2:
            continue
        p = p - p.mean(0)
        places = chain_layout(formation, len(p), spacing)[1]
        shapes = [places, places * [1.0, -1.0]] if formation in ("wedge", "diamond") else [places]
        best = None
        for s in shapes:
            s = s - s.mean(0)
            rows, cols = linear_sum_assignment(-(p @ s.T))
            off = np.linalg.norm(p[rows] - s[cols], axis=1) / spacing
            if best is None or off.mean() < best.mean():
                best = off
        mean[b], worst[b] = best.mean(), best.max()
    return mean, worst


def chain_error(pos: np.ndarray, active: np.ndarray, formation: str, spacing: float) -> np.ndarray:
    """The mean of :func:`chain_match` ``[B]``: 0 for the exact shape, whoever stands where."""
    return chain_match(pos, active, formation, spacing)[0]
