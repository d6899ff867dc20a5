"""The s-bot camera: range, bearing and colour of nearby lit LED sectors, for all robots at once."""

from __future__ import annotations

import numpy as np

from swarmenv.sensing.pairs import distance, near_pairs

__all__ = ["camera", "sector_points"]


def sector_points(pos: np.ndarray, angle: np.ndarray, radius: float) -> np.ndarray:
    """World positions ``[B, R, 8, 2]`` of each robot's 8 LED sectors (sector ``s`` is
    centred on bearing 45°·s, counter-clockwise from the front)."""
    at = angle[..., None] + np.arange(8) * (np.pi / 4)
    return pos[..., None, :] + radius * np.stack([np.cos(at), np.sin(at)], -1)


DENSE_UP_TO = 32
"""Robots a world up to which the camera compares every robot with every LED sector at once;
above it a k-d tree finds the robots near enough to matter (the same readings, bit for bit)."""


def camera(pos: np.ndarray, angle: np.ndarray, leds: np.ndarray, radius: float, view: float = 0.5,
           k: int = 16, noise: float = 0.0, rng: np.random.Generator | None = None) -> np.ndarray:
    """What every robot sees ``[B, R, k, 4]``: for the ``k`` closest lit LED sectors of other
    robots within ``view`` metres, (present, range m, bearing rad in the robot's frame,
    colour code), closest first (equal ranges: the lower robot and sector first); absent
    entries are zeros.

    ``leds[B, R, 8]`` holds colour codes (0 off). Sectors are seen through other robots
    (no occlusion). ``noise`` is the std of range (as a fraction) and bearing (radians).
    """
    b, n = pos.shape[:2]
    k_eff = min(k, n * 8)
    pts = sector_points(pos, angle, radius).reshape(b, n * 8, 2)
    colour = leds.reshape(b, n * 8)
    if n <= DENSE_UP_TO:
        d, r, col = _all_pairs(pos, pts, colour, view, k_eff)
    else:
        d, r, col = _near_pairs(pos, pts, colour, view, radius, k_eff)
    present = np.isfinite(d)
    bearing = np.arctan2(r[..., 1], r[..., 0]) - angle[..., None]
    bearing = np.mod(bearing + np.pi, 2 * np.pi) - np.pi
    if noise > 0:
        if rng is None:
            raise ValueError("camera noise needs a seeded rng")
        d = d * (1.0 + noise * rng.standard_normal(d.shape))
        bearing = bearing + noise * rng.standard_normal(bearing.shape)
    out = np.zeros((b, n, k, 4))
    out[..., :k_eff, 0] = present
    out[..., :k_eff, 1] = np.where(present, d, 0.0)
    out[..., :k_eff, 2] = np.where(present, bearing, 0.0)
    out[..., :k_eff, 3] = np.where(present, col, 0)
    return out


def _all_pairs(pos, pts, colour, view: float, k_eff: int):
    """Range ``[B, R, k]`` (inf where absent), offset ``[B, R, k, 2]`` and colour of the
    closest sectors, every robot against every sector."""
    n = pos.shape[1]
    rel = pts[:, None, :, :] - pos[:, :, None, :]  # [B, R, R·8, 2]
    dist = distance(rel)
    owner = np.repeat(np.arange(n), 8)
    mine = owner[None, None, :] == np.arange(n)[None, :, None]
    visible = (colour[:, None, :] > 0) & (dist <= view) & ~mine
    dist = np.where(visible, dist, np.inf)
    near = np.argsort(dist, axis=-1, kind="stable")[..., :k_eff]
    d = np.take_along_axis(dist, near, -1)
    r = np.take_along_axis(rel, near[..., None].repeat(2, -1), 2)
    col = np.take_along_axis(np.broadcast_to(colour[:, None, :], dist.shape), near, -1)
    return d, r, col


def _near_pairs(pos, pts, colour, view: float, radius: float, k_eff: int):
    """As :func:`_all_pairs`, over the robot pairs whose centres are within reach only: a
    sector of robot j within ``view`` of robot i puts j's centre within ``view + radius``."""
    b, n = pos.shape[:2]
    d = np.full((b, n, k_eff), np.inf)
    r = np.zeros((b, n, k_eff, 2))
    col = np.zeros((b, n, k_eff), dtype=colour.dtype)
    sector = np.arange(8)
    for w in range(b):
        me, other = near_pairs(pos[w], pos[w], view + radius)
        apart = me != other
        me = np.repeat(me[apart], 8)
        idx = (other[apart, None] * 8 + sector).reshape(-1)
        lit = colour[w, idx] > 0
        me, idx = me[lit], idx[lit]
        rel = pts[w, idx] - pos[w, me]
        dist = distance(rel)
        seen = dist <= view
        me, idx, rel, dist = me[seen], idx[seen], rel[seen], dist[seen]
        order = np.lexsort((idx, dist, me))  # by robot, then range, then sector: as the stable sort
        me, idx, rel, dist = me[order], idx[order], rel[order], dist[order]
        rank = np.arange(len(me)) - np.searchsorted(me, me, side="left")
        keep = rank < k_eff
        me, rank = me[keep], rank[keep]
        d[w, me, rank] = dist[keep]
        r[w, me, rank] = rel[keep]
        col[w, me, rank] = colour[w, idx[keep]]
    return d, r, col
