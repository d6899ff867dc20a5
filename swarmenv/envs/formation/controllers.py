"""Reference formation controllers as batched controllers: physicomimetic lattices and chain formations."""

from __future__ import annotations

import math

import numpy as np

from swarmenv.envs.formation.config import FormationConfig
from swarmenv.envs.formation.shapes import CHAINS, chain_layout, chain_links

__all__ = ["CONTROLLERS", "ChainController", "Physicomimetics", "make_controller"]

CONTROLLERS = ("physicomimetics-triangle", "physicomimetics-square", "chain-line", "chain-column",
               "chain-wedge", "chain-diamond")


def _neighbours(obs: np.ndarray, k: int):
    nb = obs[..., 1:1 + 4 * k].reshape(*obs.shape[:2], k, 4)
    present = nb[..., 0] > 0.5
    return present, nb[..., 1], nb[..., 2], nb[..., 3].astype(np.int64)


class Physicomimetics:
    """Artificial physics (Spears et al.): ``F = G / r^p`` toward neighbours beyond the desired
    distance D and away from those inside it, for neighbours within 1.5·D, capped at F_max,
    integrated with viscous friction. With two spins (even and odd ids), same-spin neighbours
    want √2·D and the others D, which makes a square lattice instead of a triangular one.
    """

    def __init__(self, config: FormationConfig, square: bool = False, gravity: float | None = None,
                 power: float = 2.0, f_max: float = 1.0, friction: float = 0.4,
                 gain: float = 0.6) -> None:
        self.k = config.max_neighbours
        self.spacing = config.spacing
        self.square = square
        self.gravity = f_max * config.spacing ** power if gravity is None else gravity
        self.power, self.f_max, self.friction, self.gain = power, f_max, friction, gain
        self.v: np.ndarray | None = None

    def reset(self, n_worlds: int) -> None:
        """Forget the velocities (a new episode)."""
        self.v = None

    def act(self, obs: np.ndarray) -> np.ndarray:
        present, rng, bearing, ids = _neighbours(obs, self.k)
        own = obs[..., 0].astype(np.int64)[..., None]
        want = np.full(rng.shape, self.spacing)
        if self.square:
            want = np.where((ids % 2) == (own % 2), math.sqrt(2.0) * self.spacing, want)
        use = present & (rng <= 1.5 * want) & (rng > 1e-9)
        mag = np.minimum(self.gravity / np.maximum(rng, 1e-9) ** self.power, self.f_max)
        sign = np.where(rng > want, 1.0, -1.0)
        f = np.where(use, sign * mag, 0.0)
        force = np.stack([(f * np.cos(bearing)).sum(-1), (f * np.sin(bearing)).sum(-1)], axis=-1)
        if self.v is None or self.v.shape != force.shape:
            self.v = np.zeros_like(force)
        self.v = (1.0 - self.friction) * self.v + self.gain * force
        norm = np.linalg.norm(self.v, axis=-1, keepdims=True)
        self.v = np.where(norm > 1.0, self.v / np.maximum(norm, 1e-12), self.v)
        self.v[obs[..., 0] < 0] = 0.0
        return self.v.copy()


class ChainController:
    """Chain formations: every robot keeps its place beside a *friend*.

    From the ids of the neighbours it senses, a robot picks as friend the nearest lower id on
    its own arm (else the lowest id it senses, the leader's side) and steers to its place
    relative to that friend; a robot sensing no lower id leads (it holds still, or heads for
    the goal). Drop-outs need no repair: the next lower id simply becomes the friend.
    """

    def __init__(self, config: FormationConfig, formation: str, gain: float = 1.5,
                 avoid: float = 0.5) -> None:
        if formation not in CHAINS:
            raise ValueError(f"unknown chain formation {formation!r}; valid: {', '.join(CHAINS)}")
        self.k = config.max_neighbours
        self.spacing = config.spacing
        self.arm, target = chain_layout(formation, config.n_robots, config.spacing)
        self.links = chain_links(self.arm, target)
        self.v_max = config.v_max
        self.gain, self.avoid = gain, avoid
        self.goal_at = 1 + 4 * config.max_neighbours

    def act(self, obs: np.ndarray) -> np.ndarray:
        present, rng, bearing, ids = _neighbours(obs, self.k)
        own = obs[..., 0].astype(np.int64)
        rel = np.stack([rng * np.cos(bearing), rng * np.sin(bearing)], axis=-1)  # [B, R, k, 2]
        lower = present & (ids < own[..., None])
        same_arm = lower & (self.arm[ids] == self.arm[own][..., None])
        # friend: highest lower id on my arm, else the lowest id I can sense
        score_arm = np.where(same_arm, ids, -1)
        score_low = np.where(lower, -ids, -(10 ** 9))
        pick_arm = np.argmax(score_arm, axis=-1)
        pick_low = np.argmax(score_low, axis=-1)
        has_arm = same_arm.any(-1)
        has_low = lower.any(-1)
        pick = np.where(has_arm, pick_arm, pick_low)
        friend_id = np.take_along_axis(ids, pick[..., None], -1)[..., 0]
        friend_rel = np.take_along_axis(rel, pick[..., None, None].repeat(2, -1), 2)[:, :, 0]
        # my place beside the friend; a friend off my arm (not yet found) is only approached
        place = np.where(has_arm[..., None], self.links[own], 0.0)
        err = friend_rel + place
        del friend_id
        v = np.where(has_low[..., None], self.gain * err, 0.0)
        # leaders head for the goal, if there is one
        goal = obs[..., self.goal_at] > 0.5
        g = np.stack([obs[..., self.goal_at + 1] * np.cos(obs[..., self.goal_at + 2]),
                      obs[..., self.goal_at + 1] * np.sin(obs[..., self.goal_at + 2])], -1)
        v = np.where((~has_low & goal)[..., None], 0.5 * g, v)
        # keep clear of anyone much closer than the spacing
        close = present & (rng < 0.5 * self.spacing) & (rng > 1e-9)
        push = np.where(close[..., None], -rel / np.maximum(rng, 1e-9)[..., None] ** 2, 0.0).sum(2)
        v = v + self.avoid * self.spacing * push
        v = v / self.v_max / 2.0  # metres of error → fractions of top speed (2 s to close)
        norm = np.linalg.norm(v, axis=-1, keepdims=True)
        return np.where(norm > 1.0, v / np.maximum(norm, 1e-12), v)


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
