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

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np

from swarmenv.sim.ground import GroundMap, grid_arrays
from swarmenv.sim.sbot import SBots
from swarmenv.sim.support_kernels import _depths, _screen, _whole

__all__ = ["Falls", "FootSpec", "RimCache", "StoodStill", "entity_labels", "support_depth", "unsupported"]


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
    gripping = np.ascontiguousarray(gripping, dtype=np.int64)
    alive = np.ascontiguousarray(np.broadcast_to(alive, gripping.shape), dtype=np.bool_)
    out = np.empty(gripping.shape, dtype=np.int64)
    _components(gripping, alive, out)
    return out


@numba.njit(cache=True, inline="always")
def _root(parent, x: int) -> int:
    while parent[x] != x:
        parent[x] = parent[parent[x]]  # path halving
        x = parent[x]
    return x


@numba.njit(cache=True)
def _components(gripping, alive, out) -> None:
    """Union-find over the grips between live robots; a set's root is always its smallest
    index, since of two roots the smaller becomes the parent."""
    b, r = gripping.shape
    parent = np.arange(b * r)
    for w in range(b):
        for i in range(r):
            j = gripping[w, i]
            if j >= 0 and alive[w, i] and alive[w, j]:
                x, y = _root(parent, w * r + i), _root(parent, w * r + j)
                if x < y:
                    parent[y] = x
                elif y < x:
                    parent[x] = y
    for w in range(b):
        for i in range(r):
            out[w, i] = _root(parent, w * r + i) if alive[w, i] else -1


class RimCache:
    """The support extremes of footprints that reach a hole, kept per robot (flat index over
    ``[B, R]``) while its centre stays exactly where it was: they depend on nothing but the
    centre and the ground, so a robot standing still (most of a line waiting at the gap) is not
    traced again. One cache serves one ground map and one :class:`FootSpec`."""

    def __init__(self, robots: int, directions: int) -> None:
        self.valid = np.zeros(robots, dtype=bool)
        self.centre = np.zeros((robots, 2))
        self.val = np.empty((robots, directions))
        self.ext = np.empty((robots, directions, 2))
        self.state = np.array([-1, 0], dtype=np.int64)
        """Whether the traces kept are of nearest-only rims (−1: none yet), and how many
        footprints were traced so far."""

    @property
    def traced(self) -> int:
        """Footprints traced so far (the misses)."""
        return int(self.state[1])


@functools.cache
def _directions(n: int) -> np.ndarray:
    """Unit vectors ``[n, 2]`` at angles 2πk/n, in which a support's outline is traced."""
    k = np.arange(n)
    u = np.ascontiguousarray(np.stack([np.cos(2 * np.pi * k / n), np.sin(2 * np.pi * k / n)], -1))
    u.flags.writeable = False
    return u


def support_depth(pos: np.ndarray, labels: np.ndarray, ground: GroundMap,
                  foot: FootSpec = FootSpec(), cache: RimCache | None = None) -> np.ndarray:
    """How far ``[B, R]`` each robot's entity has its centre of mass inside its support
    (negative outside, −inf with no support; nan for robots labelled −1).

    The support's convex hull is traced by its extreme point in each of ``directions``
    directions, and the depth is the least distance from the centre of mass to the lines
    through consecutive extreme points: the hull's sides. A robot whose footprint reaches
    no hole stands on all of it, a disc, whose extreme points are exact. ``cache`` keeps the
    traced footprints of robots that have not moved (the same answers). One compiled pass.
    """
    flat = np.ascontiguousarray(pos, dtype=np.float64).reshape(-1, 2)
    lab = np.ascontiguousarray(labels, dtype=np.int64).reshape(-1)
    if cache is not None and cache.valid.size < lab.size and (lab[cache.valid.size:] >= 0).any():
        beyond = cache.valid.size + int(np.flatnonzero(lab[cache.valid.size:] >= 0).max())
        raise ValueError(f"robot {beyond} is beyond this cache of {cache.valid.size} robots")
    out = np.empty(lab.size)
    _depths(flat, lab, *_trace_args(ground, foot), cache is not None,
            *((cache.valid, cache.centre, cache.val, cache.ext, cache.state) if cache is not None
              else _NO_CACHE), out)
    return out.reshape(labels.shape)


_NO_CACHE = (np.zeros(0, dtype=bool), np.zeros((0, 2)), np.zeros((0, 1)), np.zeros((0, 1, 2)),
             np.array([-1, 0], dtype=np.int64))


def _trace_args(ground: GroundMap, foot: FootSpec) -> tuple:
    """What :func:`~swarmenv.sim.support_kernels._depths` takes of the ground and the feet."""
    # neighbouring rim samples' heights differ by this: far more than rounding, only the two
    # nearest a direction can be its extreme
    gap = foot.radius * (1 - math.cos(2 * math.pi / foot.directions))
    return (_directions(foot.directions), foot.radius, foot.radius ** 2, foot.nudge, gap,
            ground.holes, ground.near_grid(foot.radius).args(), ground.grid_args(),
            *ground.pipes()[:2], grid_arrays(ground.pipe_grid(foot.radius)))


def _on_whole_discs(p: np.ndarray, lab: np.ndarray, n_labels: int, ground: GroundMap,
                    foot: FootSpec) -> np.ndarray:
    """Which robots (centres ``p[n, 2]``, entity labels ``lab[n]`` below ``n_labels``) belong to
    an entity that stands for sure, with no hull to trace: most robots, most of the time.

    An entity none of whose footprints reaches a hole stands on their whole discs. Its centre
    of mass, the mean of its robots' centres, lies at least ``radius`` inside the hull H of
    those discs. The hull traced in D directions has its corners on H, and between two of
    them H turns by 2π/D, so it lies within (L/2)·tan(π/D) of the side joining them, L the
    side's length, at most H's diameter, 2·(the farthest centre from the centre of mass +
    radius). The centre of mass is then at least radius − (that + radius)·tan(π/D) inside the
    traced hull: past ``margin``, it stands."""
    out = np.empty(len(p), dtype=bool)
    _whole(np.ascontiguousarray(p[:, 0], dtype=np.float64), np.ascontiguousarray(p[:, 1], dtype=np.float64),
           np.ascontiguousarray(lab, dtype=np.int64), n_labels, *_screen_args(ground, foot), out)
    return out


def _screen_args(ground: GroundMap, foot: FootSpec) -> tuple:
    """What :func:`_on_whole_discs`'s test takes after the robots: radius, tan(π/D), the bar,
    the holes and their grid."""
    return (foot.radius, math.tan(math.pi / foot.directions), foot.margin + 1e-6, ground.holes,
            *ground.near_grid(foot.radius).args())


class StoodStill:
    """The entities as they were at the last check: their labels and the bits of their robots'
    centres. An entity none of whose robots moved (bit for bit), none joined or left, is not
    checked again: support depends on nothing else (the ground does not change), and every
    entity that did not stand then fell, so these stand again. Call it at every check of one
    swarm (:func:`unsupported`), or its memory is stale."""

    def __init__(self) -> None:
        self.labels: np.ndarray | None = None
        """Flat entity labels ``[n]`` at the last check (−1: out of play)."""
        self.bits: np.ndarray | None = None
        """The bits of the robots' centres ``int64[n, 2]`` at the last check."""

    def _bind(self, n: int) -> bool:
        """Arrays for ``n`` robots; whether they hold the last check's."""
        if self.labels is not None and self.labels.shape == (n,):
            return True
        self.labels, self.bits = np.full(n, -1, dtype=np.int64), np.zeros((n, 2), dtype=np.int64)
        return False


def unsupported(pos: np.ndarray, gripping: np.ndarray, alive: np.ndarray, ground: GroundMap,
                foot: FootSpec = FootSpec(), cache: RimCache | None = None,
                still: StoodStill | None = None) -> np.ndarray:
    """Which live robots ``[B, R]`` belong to an entity that does not stand (see module);
    ``cache`` as :func:`support_depth`'s; with ``still`` (kept from check to check) the
    entities as they stood at the last check are not checked again. The entities on their
    whole discs (:func:`_on_whole_discs`) are not traced."""
    labels = entity_labels(gripping, alive).ravel()
    flat = np.ascontiguousarray(pos, dtype=np.float64).reshape(-1, 2)
    still = still if still is not None else StoodStill()
    known = still._bind(labels.size)
    keep = np.empty(labels.size, dtype=np.int64)
    _screen(flat, labels, known, still.labels, still.bits, *_screen_args(ground, foot), keep)
    depth = support_depth(flat, keep, ground, foot, cache)
    return alive & (keep >= 0).reshape(alive.shape) & ~(depth >= foot.margin).reshape(alive.shape)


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
        self.rims = RimCache(self.fallen.size, foot.directions)
        """The traced footprints of robots standing still near a hole."""
        self.still = StoodStill()
        """The entities as they stood at the last check (not checked again)."""

    def check(self, pos: np.ndarray) -> np.ndarray:
        """Drop the entities that no longer stand, given robot positions ``[B, R, 2]``;
        returns the robots that fell now ``[B, R]``."""
        gripping = np.stack([b.gripping for b in self.bots])
        down = unsupported(pos, gripping, ~self.fallen, self.ground, self.foot, self.rims, self.still)
        for w, i in np.argwhere(down):  # falls are rare events: a loop over them is cheap
            self.bots[w].fall(int(i))
        self.fallen |= down
        return down

    @property
    def casualties(self) -> np.ndarray:
        """Robots fallen so far in each world ``[B]``."""
        return self.fallen.sum(1)
