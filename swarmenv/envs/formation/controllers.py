"""Reference formation controllers as batched controllers: physicomimetic lattices and chain formations."""

from __future__ import annotations

import math

import numpy as np

from swarmenv.envs.formation.config import FormationConfig
from swarmenv.envs.formation.shapes import CHAINS, chain_layout

__all__ = ["CONTROLLERS", "ChainController", "Physicomimetics", "make_controller"]

CONTROLLERS = ("physicomimetics-triangle", "physicomimetics-square", "chain-line", "chain-column",
               "chain-wedge", "chain-diamond")


def _neighbours(obs: np.ndarray, k: int):
    nb = obs[..., 1:1 + 4 * k].reshape(*obs.shape[:2], k, 4)
    present = nb[..., 0] > 0.5
    return present, nb[..., 1], nb[..., 2], nb[..., 3].astype(np.int64)


class Physicomimetics:
    """Artificial physics (Spears et al.): ``F = G / r^p`` toward neighbours beyond the desired
    distance D and away from those inside it, for neighbours within 1.5·D, capped at F_max
    (``repel``·F_max for repulsion), integrated with viscous friction. With two spins (even
    and odd ids), same-spin neighbours want √2·D and the others D, which makes a square
    lattice instead of a triangular one. A robot that loses all neighbours heads back to
    where it last saw them.
    """

    def __init__(self, config: FormationConfig, square: bool = False, gravity: float | None = None,
                 power: float = 2.0, f_max: float = 1.0, friction: float = 0.4,
                 gain: float = 0.6, repel: float = 3.0) -> None:
        self.k = config.max_neighbours
        self.spacing = config.spacing
        self.square = square
        self.gravity = f_max * config.spacing ** power if gravity is None else gravity
        self.power, self.f_max, self.friction, self.gain = power, f_max, friction, gain
        self.repel = repel
        self.step_m = config.v_max * config.dt  # metres moved a step at full speed
        self.v: np.ndarray | None = None
        self.home: np.ndarray | None = None

    def reset(self, n_worlds: int) -> None:
        """Forget the velocities and the swarm's last seen place (a new episode)."""
        self.v = self.home = None

    def act(self, obs: np.ndarray) -> np.ndarray:
        present, rng, bearing, ids = _neighbours(obs, self.k)
        own = obs[..., 0].astype(np.int64)[..., None]
        want = np.full(rng.shape, self.spacing)
        if self.square:
            want = np.where((ids % 2) == (own % 2), math.sqrt(2.0) * self.spacing, want)
        use = present & (rng <= 1.5 * want) & (rng > 1e-9)
        raw = self.gravity / np.maximum(rng, 1e-9) ** self.power
        # repulsion may exceed the attraction cap, or neighbours pulling from all sides
        # jam pairs of robots together (the clustering failure of plain artificial physics)
        f = np.where(rng > want, np.minimum(raw, self.f_max), -np.minimum(raw, self.repel * self.f_max))
        f = np.where(use, f, 0.0)
        force = np.stack([(f * np.cos(bearing)).sum(-1), (f * np.sin(bearing)).sum(-1)], axis=-1)
        if self.v is None or self.v.shape != force.shape:
            self.v = np.zeros_like(force)
            self.home = np.zeros_like(force)
        self.v = (1.0 - self.friction) * self.v + self.gain * force
        # a robot that lost everyone heads back to where it last saw its neighbours
        seen = present.any(-1)
        rel = np.stack([rng * np.cos(bearing), rng * np.sin(bearing)], -1)
        centroid = (rel * present[..., None]).sum(2) / np.maximum(present.sum(-1), 1)[..., None]
        lost = ~seen & (np.linalg.norm(self.home, axis=-1) > 1e-6)
        back = self.home / np.maximum(np.linalg.norm(self.home, axis=-1, keepdims=True), 1e-9)
        self.v = np.where(lost[..., None], back, self.v)
        norm = np.linalg.norm(self.v, axis=-1, keepdims=True)
        self.v = np.where(norm > 1.0, self.v / np.maximum(norm, 1e-12), self.v)
        self.home = np.where(seen[..., None], centroid, self.home - self.v * self.step_m)
        return self.v.copy()


class ChainController:
    """Chain formations: every robot keeps its place beside a *friend*.

    A robot knows the formation's shape and its own slot in it (from its id). Each sensed
    neighbour j tells it where its own place is, ``rel_j + target_i − target_j``, exactly so
    once j is in place; a robot trusts the lowest id it has seen (the leader, robot 0, holds
    still and is always right) and remembers that estimate while it travels, updating it by
    its own motion. Once its friend (the previous robot on its arm) is in sight it steers to
    the friend's side directly. After a drop-out the next lower id on the arm is the friend.
    """

    def __init__(self, config: FormationConfig, formation: str, gain: float = 1.0,
                 avoid: float = 0.3, patience: int = 100, search: int = 400) -> None:
        if formation not in CHAINS:
            raise ValueError(f"unknown chain formation {formation!r}; valid: {', '.join(CHAINS)}")
        self.k = config.max_neighbours
        self.spacing = config.spacing
        self.arm, self.target = chain_layout(formation, config.n_robots, config.spacing)
        self.v_max, self.step_m = config.v_max, config.v_max * config.dt
        self.gain, self.avoid, self.patience, self.search = gain, avoid, patience, search
        self.goal_at = 1 + 4 * config.max_neighbours
        self.place: np.ndarray | None = None

    def reset(self, n_worlds: int) -> None:
        """Forget the remembered places (a new episode)."""
        self.place = None

    def act(self, obs: np.ndarray) -> np.ndarray:
        present, rng, bearing, ids = _neighbours(obs, self.k)
        own = obs[..., 0].astype(np.int64)
        rel = np.stack([rng * np.cos(bearing), rng * np.sin(bearing)], axis=-1)  # [B, R, k, 2]
        if self.place is None or self.place.shape != (*own.shape, 2):
            self.place = np.zeros((*own.shape, 2))
            self.ref = np.full(own.shape, np.iinfo(np.int64).max, dtype=np.int64)
            self.age = np.zeros(own.shape, dtype=np.int64)
        estimate = rel + self.target[own][:, :, None, :] - self.target[ids]
        # the best reference in sight: the lowest id (leaders first); stale ones are dropped
        cand = np.where(present, ids, np.iinfo(np.int64).max)
        best = np.argmin(cand, axis=-1)
        best_id = np.take_along_axis(cand, best[..., None], -1)[..., 0]
        best_est = np.take_along_axis(estimate, best[..., None, None].repeat(2, -1), 2)[:, :, 0]
        self.age += 1
        stale = self.age > self.patience
        take = (best_id < own) & ((best_id <= self.ref) | stale)
        self.place = np.where(take[..., None], best_est, self.place)
        self.ref = np.where(take, best_id, self.ref)
        self.age = np.where(take, 0, self.age)
        # the friend in sight: the highest lower id on my arm
        on_arm = present & (ids < own[..., None]) & (self.arm[ids] == self.arm[own][..., None])
        pick = np.argmax(np.where(on_arm, ids, -1), axis=-1)
        has_friend = on_arm.any(-1)
        friend = np.take_along_axis(ids, pick[..., None], -1)[..., 0]
        friend_rel = np.take_along_axis(rel, pick[..., None, None].repeat(2, -1), 2)[:, :, 0]
        direct = friend_rel + self.target[own] - self.target[friend]
        err = np.where(has_friend[..., None], direct, self.place)
        # never saw a lower id: search toward the leader's side of the formation for a while,
        # then take the lead (robot 0 leads from the start)
        unseen = self.ref == np.iinfo(np.int64).max
        leader = unseen & ((own == 0) | (self.age > self.search))
        # searching: follow the lowest id in sight (it knows more), or head for the front
        front = -self.target[own]
        front = front / np.maximum(np.linalg.norm(front, axis=-1, keepdims=True), 1e-9)
        lowest_rel = np.take_along_axis(rel, best[..., None, None].repeat(2, -1), 2)[:, :, 0]
        any_seen = present.any(-1)
        follow = lowest_rel * (1.0 - 0.8 * self.spacing
                               / np.maximum(np.linalg.norm(lowest_rel, axis=-1, keepdims=True), 1e-9))
        search = np.where(any_seen[..., None], follow, self.v_max * front)
        v = np.where(unseen[..., None], search, self.gain * err)
        v = np.where(leader[..., None], 0.0, v)
        goal = obs[..., self.goal_at] > 0.5
        g = np.stack([obs[..., self.goal_at + 1] * np.cos(obs[..., self.goal_at + 2]),
                      obs[..., self.goal_at + 1] * np.sin(obs[..., self.goal_at + 2])], -1)
        v = np.where((leader & goal)[..., None], 0.5 * g, v)
        close = present & (rng < 0.6 * self.spacing) & (rng > 1e-9)
        push = np.where(close[..., None], -rel / np.maximum(rng, 1e-9)[..., None] ** 2, 0.0).sum(2)
        v = (v + self.avoid * self.spacing * push) / self.v_max / 2.0  # close the error in ~2 s
        norm = np.linalg.norm(v, axis=-1, keepdims=True)
        v = np.where(norm > 1.0, v / np.maximum(norm, 1e-12), v)
        self.place = self.place - v * self.step_m  # my own motion moves the remembered place
        return v


def make_controller(name: str, config: FormationConfig):
    """A reference controller by name (see CONTROLLERS)."""
    if name == "physicomimetics-triangle":
        return Physicomimetics(config, square=False)
    if name == "physicomimetics-square":
        return Physicomimetics(config, square=True)
    if name.startswith("chain-") and name[6:] in CHAINS:
        return ChainController(config, name[6:])
    raise ValueError(f"unknown formation controller {name!r}; valid: {', '.join(CONTROLLERS)}")


def formation_of(name: str) -> str:
    """The formation a controller builds."""
    if name not in CONTROLLERS:
        raise ValueError(f"unknown formation controller {name!r}; valid: {', '.join(CONTROLLERS)}")
    return name.split("-", 1)[1]
