"""Formation shapes and their quality metrics (spec/formation.md), as array maths over worlds."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["CHAINS", "LATTICE_ANGLE", "angle_error", "chain_error", "chain_friends", "chain_layout",
           "chain_links", "nn_error"]

CHAINS = ("line", "column", "wedge", "diamond")
LATTICE_ANGLE = {"triangle": 60.0, "square": 90.0}


def chain_layout(formation: str, n: int, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """(arm[n], target[n, 2]): each robot's arm and its place relative to the leader (robot 0).

    The formation heads along +x. Line: side by side to the leader's right; column: one
    behind the other; wedge: a V, odd ids on the left arm, even ids on the right; diamond:
    the two arms open out for the first half of their length and close in for the rest.
    """
    arm = np.zeros(n, dtype=np.int64)
    target = np.zeros((n, 2))
    i = np.arange(n)
    if formation == "line":
        target[:, 1] = -i * spacing
    elif formation == "column":
        target[:, 0] = -i * spacing
    elif formation in ("wedge", "diamond"):
        a = spacing / math.sqrt(2.0)
        arm[1:] = np.where(i[1:] % 2 == 1, 1, 2)
        j = (i + 1) // 2
        side = np.where(arm == 1, 1.0, -1.0)
        lateral = j.astype(float)
        if formation == "diamond" and n > 1:
            out = j.max() // 2 + 1  # the arms never meet: nobody shares the rear place
            lateral = np.where(j <= out, j, 2 * out - j).astype(float)
        target[:, 0] = -j * a
        target[:, 1] = side * lateral * a
        target[0] = 0.0
    else:
        raise ValueError(f"{formation!r} is not a chain formation; chains: {', '.join(CHAINS)}")
    return arm, target


def chain_links(arm: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Each robot's place relative to its friend in the full formation ``[n, 2]`` (0 for the
    leader). After a drop-out the chain closes up: a robot keeps this offset to whichever
    robot is now its friend."""
    links = np.zeros_like(target)
    last: dict[int, int] = {}
    for i in range(1, len(arm)):
        links[i] = target[i] - target[last.get(int(arm[i]), 0)]
        last[int(arm[i])] = i
    return links


def chain_friends(arm: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Each robot's friend ``[B, R]``: the nearest lower active id on its arm, else the lowest
    active id (the leader); −1 for the leader itself and for inactive robots."""
    n_worlds, n = active.shape
    friends = np.full((n_worlds, n), -1, dtype=np.int64)
    for b in range(n_worlds):  # only re-run when robots drop out
        ids = np.nonzero(active[b])[0]
        if len(ids) == 0:
            continue
        leader = ids[0]
        last: dict[int, int] = {}
        for i in ids[1:]:
            friends[b, i] = last.get(int(arm[i]), leader)
            last[int(arm[i])] = i
    return friends


def _pairwise(pos: np.ndarray, active: np.ndarray) -> np.ndarray:
    d = np.linalg.norm(pos[:, :, None, :] - pos[:, None, :, :], axis=-1)
    n = pos.shape[1]
    d[:, np.arange(n), np.arange(n)] = np.inf
    d[~active] = np.inf
    d[~active[:, None, :].repeat(n, axis=1)] = np.inf
    return d


def nn_error(pos: np.ndarray, active: np.ndarray, spacing: float) -> np.ndarray:
    """Mean relative error of each active robot's nearest-neighbour distance against R ``[B]``."""
    d = _pairwise(pos, active).min(axis=2)
    err = np.abs(d - spacing) / spacing
    err = np.where(active & np.isfinite(d), err, np.nan)
    return np.nan_to_num(np.nanmean(err, axis=1), nan=0.0) if err.size else np.zeros(len(pos))


def angle_error(pos: np.ndarray, active: np.ndarray, spacing: float, base: float,
                k: int = 8) -> np.ndarray:
    """Mean deviation (degrees) of the angles between a robot's close neighbours (within
    1.2·R, at most its ``k`` nearest) from multiples of ``base`` (60° triangular, 90° square)
    ``[B]``."""
    d = _pairwise(pos, active)
    k = min(k, pos.shape[1] - 1)
    if k < 2:
        return np.zeros(len(pos))
    near = np.argpartition(d, k - 1, axis=2)[:, :, :k]  # [B, i, k]
    dk = np.take_along_axis(d, near, axis=2)
    close = dk < 1.2 * spacing
    other = np.take_along_axis(pos[:, None, :, :].repeat(pos.shape[1], 1),
                               near[..., None].repeat(2, -1), axis=2)
    diff = other - pos[:, :, None, :]
    bearing = np.degrees(np.arctan2(diff[..., 1], diff[..., 0]))  # [B, i, k]
    rel = bearing[..., :, None] - bearing[..., None, :]  # [B, i, k, k]
    dev = np.mod(rel, base)
    dev = np.minimum(dev, base - dev)
    pair = close[..., :, None] & close[..., None, :] & ~np.eye(k, dtype=bool)
    count = pair.sum(axis=(1, 2, 3))
    return np.where(count > 0, np.where(pair, dev, 0.0).sum(axis=(1, 2, 3)) / np.maximum(count, 1),
                    0.0)


def chain_error(pos: np.ndarray, friends: np.ndarray, links: np.ndarray,
                spacing: float) -> np.ndarray:
    """Mean distance of each follower from its place beside its friend, over R ``[B]``."""
    has = friends >= 0
    f = np.where(has, friends, 0)
    friend_pos = np.take_along_axis(pos, f[..., None].repeat(2, axis=-1), axis=1)
    want = friend_pos + links[None, :, :]
    err = np.linalg.norm(pos - want, axis=-1) / spacing
    err = np.where(has, err, 0.0)
    return err.sum(axis=1) / np.maximum(has.sum(axis=1), 1)
