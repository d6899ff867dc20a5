"""Who stands and who falls: grip-graph entities, their centres of mass, and their support by floor and pipes.

Support is static balance. The ground carries a robot wherever its footprint (a disc
round its centre) lies over anything but a hole, and along the top line of a pipe where
that line crosses the footprint: a pipe is round, so it gives a line, never an area. An
entity (a robot alone, or robots gripped together, which move as one rigid body) stands
while its centre of mass lies inside the convex hull of all its members' support, at
least ``margin`` from the hull's edge; otherwise it tips over and falls. So a robot falls
once its centre crosses a hole's edge, a line of robots bridges a gap while its ends
stand on both sides of its centre of mass, a robot on one pipe (support on one line
through its centre) falls, and two robots gripped side by side, each on its own pipe,
are carried between the two lines.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from swarmenv.sim.ground import HOLE, PIPE, GroundMap, clip_to_disc
from swarmenv.sim.sbot import SBots

__all__ = ["Falls", "FootSpec", "entity_labels", "support_depth", "unsupported"]


@dataclass(frozen=True)
class FootSpec:
    """How s-bots stand on the ground."""

    radius: float = 0.058
    """The ground carries a robot wherever it lies under this disc round the robot's centre
    (m; its tracks and chassis span the s-bot's body)."""
    margin: float = 0.005
    """An entity stands only with its centre of mass this far (m) inside its support: any
    closer to the edge and it tips over."""
    directions: int = 64
    """Directions in which the outline of an entity's support is traced; a footprint's rim
    is sampled at as many points."""
    nudge: float = 1e-6
    """How far (m) past a hole's side a point is read to tell floor from hole."""


def entity_labels(gripping: np.ndarray, alive: np.ndarray) -> np.ndarray:
    """Entities as labels ``[B, R]``: robots gripped together, directly or through others,
    share a label (unique over all worlds: the smallest flat index among them); robots
    not ``alive`` get −1. ``gripping[b, i]`` is the robot that robot ``i`` grips, −1 for none."""
    b, r = gripping.shape
    flat = (gripping + np.arange(b)[:, None] * r).ravel()
    src = np.flatnonzero((gripping.ravel() >= 0) & alive.ravel())
    dst = flat[src]
    keep = alive.ravel()[dst]
    src, dst = src[keep], dst[keep]
    labels = np.arange(b * r)
    while True:  # propagate the smallest label along the grips both ways, until settled
        new = labels.copy()
        np.minimum.at(new, src, labels[dst])
        np.minimum.at(new, dst, labels[src])
        new = new[new]  # pointer jumping: a long line settles in few rounds
        if np.array_equal(new, labels):
            break
        labels = new
    labels[~alive.ravel()] = -1
    return labels.reshape(b, r)


def _support_points(ground: GroundMap, centre: np.ndarray, foot: FootSpec,
                    u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points ``[M, C, 2]`` whose convex hull is the support of footprints round
    ``centre[M, 2]`` that reach a hole, and which of them count ``[M, C]``: the rim over
    ground, the holes' sides inside the footprint on their floor side, the pipes' top lines
    inside it."""
    rim = centre[:, None] + foot.radius * u[None]                         # [M, D, 2]
    code = ground.ground_at(rim)
    parts, ok = [rim], [(code != HOLE) & (code != PIPE)]
    if len(ground.holes):
        a, b, normal = ground.hole_edges()
        ends, meets = clip_to_disc(a, b, centre, foot.radius)             # [M, 4H, 2, 2]
        code = ground.ground_at(ends + foot.nudge * normal[None, :, None])
        parts.append(ends.reshape(len(centre), -1, 2))
        ok.append((meets[..., None] & (code != HOLE) & (code != PIPE)).reshape(len(centre), -1))
    if len(ground.pipe_ends):
        ends, meets = clip_to_disc(ground.pipe_ends[:, 0], ground.pipe_ends[:, 1], centre,
                                   foot.radius)
        parts.append(ends.reshape(len(centre), -1, 2))
        ok.append(np.repeat(meets, 2, axis=1))
    return np.concatenate(parts, 1), np.concatenate(ok, 1)


def support_depth(pos: np.ndarray, labels: np.ndarray, ground: GroundMap,
                  foot: FootSpec = FootSpec()) -> np.ndarray:
    """How far ``[B, R]`` each robot's entity has its centre of mass inside its support
    (negative outside, −inf with no support; nan for robots labelled −1).

    The support's convex hull is traced by its extreme point in each of ``directions``
    directions, and the depth is the least distance from the centre of mass to the lines
    through consecutive extreme points: the hull's sides. A robot whose footprint reaches
    no hole stands on all of it, a disc, whose extreme points are exact.
    """
    flat, lab = pos.reshape(-1, 2), labels.ravel()
    idx = np.flatnonzero(lab >= 0)
    out = np.full(lab.shape, np.nan)
    if not len(idx):
        return out.reshape(labels.shape)
    p = flat[idx]
    _, ent = np.unique(lab[idx], return_inverse=True)
    n_ent = int(ent.max()) + 1
    count = np.bincount(ent, minlength=n_ent)
    com = np.stack([np.bincount(ent, p[:, k], n_ent) for k in (0, 1)], -1) / count[:, None]
    k = np.arange(foot.directions)
    u = np.stack([np.cos(2 * np.pi * k / foot.directions),
                  np.sin(2 * np.pi * k / foot.directions)], -1)           # [D, 2]
    ext = p[:, None] + foot.radius * u[None]                              # [n, D, 2] extreme points
    val = np.einsum("ndj,dj->nd", ext, u)
    near = ground.near_hole(p, foot.radius)
    if near.any():
        pts, ok = _support_points(ground, p[near], foot, u)              # [m, C, 2]
        v = np.where(ok[..., None], pts @ u.T, -np.inf)                   # [m, C, D]
        best = v.argmax(1)                                                # [m, D]
        val[near] = np.take_along_axis(v, best[:, None], 1)[:, 0]
        ext[near] = np.take_along_axis(pts, best[..., None], 1)
    # each entity's extreme point in each direction: its members' best
    order = np.argsort(ent, kind="stable")
    starts = np.r_[0, np.cumsum(count)[:-1]]
    top = np.maximum.reduceat(val[order], starts, axis=0)                 # [E, D]
    first = np.where(val[order] == top[ent[order]], np.arange(len(p))[:, None], len(p))
    who = np.minimum.reduceat(first, starts, axis=0)                      # [E, D]
    a = ext[order][np.minimum(who, len(p) - 1), k]                       # [E, D, 2]
    side = np.roll(a, -1, axis=1) - a
    length = np.linalg.norm(side, axis=-1)
    rel = com[:, None] - a
    cross = side[..., 0] * rel[..., 1] - side[..., 1] * rel[..., 0]
    edge = length > 1e-9
    dist = np.where(edge, cross / np.where(edge, length, 1.0), np.inf)
    depth = dist.min(1)
    # one point (or none) is no hull: nothing to balance on
    depth[~edge.any(1) | ~np.isfinite(top).all(1)] = -np.inf
    out[idx] = depth[ent]
    return out.reshape(labels.shape)


def unsupported(pos: np.ndarray, gripping: np.ndarray, alive: np.ndarray, ground: GroundMap,
                foot: FootSpec = FootSpec()) -> np.ndarray:
    """Which live robots ``[B, R]`` belong to an entity that does not stand (see module)."""
    depth = support_depth(pos, entity_labels(gripping, alive), ground, foot)
    return alive & ~(depth >= foot.margin)


class Falls:
    """Casualties in ``B`` worlds of s-bots over one ground map.

    :meth:`check` after each physics step drops every entity that does not stand: its
    robots' connections open, they stop colliding and driving and stay where they fell,
    and no robot grips them again (:meth:`swarmenv.sim.sbot.SBots.fall`).
    """

    def __init__(self, bots: Sequence[SBots], ground: GroundMap, foot: FootSpec = FootSpec()) -> None:
        self.bots, self.ground, self.foot = list(bots), ground, foot
        n = self.bots[0].n
        if any(b.n != n for b in self.bots):
            raise ValueError("every world needs the same number of s-bots")
        self.fallen = np.stack([b.gone for b in self.bots])
        """Robots that have fallen ``[B, R]``."""

    def check(self, pos: np.ndarray) -> np.ndarray:
        """Drop the entities that no longer stand, given robot positions ``[B, R, 2]``;
        returns the robots that fell now ``[B, R]``."""
        gripping = np.stack([b.gripping for b in self.bots])
        down = unsupported(pos, gripping, ~self.fallen, self.ground, self.foot)
        for w, i in np.argwhere(down):  # falls are rare events: a loop over them is cheap
            self.bots[w].fall(int(i))
        self.fallen |= down
        return down

    @property
    def casualties(self) -> np.ndarray:
        """Robots fallen so far in each world ``[B]``."""
        return self.fallen.sum(1)
