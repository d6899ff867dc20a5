"""Reference formation controllers as batched controllers: physicomimetic lattices and chain formations."""

from __future__ import annotations

import math

import numpy as np

from swarmenv.envs.formation.chain import ChainController, sensed
from swarmenv.envs.formation.config import FormationConfig
from swarmenv.envs.formation.shapes import CHAINS

__all__ = ["CONTROLLERS", "ChainController", "Physicomimetics", "formation_of", "make_controller"]

CONTROLLERS = ("physicomimetics-triangle", "physicomimetics-square", "chain-line", "chain-column",
               "chain-wedge", "chain-diamond")


class Physicomimetics:
    """Artificial physics (Spears et al.): ``F = G / r^p`` toward neighbours beyond the desired
    distance D and away from those inside it, for neighbours within 1.5·D, capped at F_max
    (``repel``·F_max for repulsion), integrated with viscous friction. With two spins (even
    and odd ids), same-spin neighbours want √2·D and the others D, which makes a square
    lattice instead of a triangular one. A robot that loses all neighbours heads back to
    where it last saw them.

    Two additions make the square lattice form reliably (with neither, 7 robots got stuck
    in rhombi or left robots hanging at a diagonal in a quarter of random starts):
    ``align`` turns each bond shorter than 1.2·D toward the nearest multiple of
    360°/``fold`` of the shared compass (a tangential force ``align·sin(fold·θ)``; by
    default on for the square lattice only, whose bonds are the different-spin ones), and
    a robot that has sensed only robots of its own spin for ``patience`` + id steps flips
    its spin, which its neighbours sense like its id (spins start as id parity).
    """

    def __init__(self, config: FormationConfig, square: bool = False, gravity: float | None = None,
                 power: float = 2.0, f_max: float = 1.0, friction: float = 0.6,
                 gain: float = 0.3, repel: float = 3.0, align: float | None = None,
                 patience: int | None = None) -> None:
        self.k = config.max_neighbours
        self.spacing = config.spacing
        self.square = square
        self.gravity = f_max * config.spacing ** power if gravity is None else gravity
        self.power, self.f_max, self.friction, self.gain = power, f_max, friction, gain
        self.repel = repel
        self.align = (0.6 if square else 0.0) if align is None else align
        self.fold = 4.0 if square else 6.0
        self.patience = (30 if square else 0) if patience is None else patience
        self.spin: np.ndarray | None = None
        self.lonely: np.ndarray | None = None
        self.step_m = config.v_max * config.dt  # metres moved a step at full speed
        self.v: np.ndarray | None = None
        self.home: np.ndarray | None = None

    def reset(self, n_worlds: int) -> None:
        """Forget the velocities and the swarm's last seen place (a new episode)."""
        self.v = self.home = self.spin = self.lonely = None

    def _same_spin(self, present: np.ndarray, ids: np.ndarray) -> np.ndarray:
        """Whether each sensed neighbour has the robot's spin ``[B, R, k]``; robots that
        have sensed only their own spin for ``patience`` + id steps flip theirs."""
        b, n = ids.shape[:2]
        if self.spin is None or self.spin.shape != (b, n):
            self.spin = np.tile(np.arange(n) % 2, (b, 1))
            self.lonely = np.zeros((b, n), dtype=np.int64)
        nb = self.spin[np.arange(b)[:, None, None], np.maximum(ids, 0)]
        same = nb == self.spin[..., None]
        if self.patience:
            alone = present.any(-1) & ~(present & ~same).any(-1)
            self.lonely = np.where(alone, self.lonely + 1, 0)
            # the wait grows with the id, so two lonely robots never flip in step
            flip = self.lonely >= self.patience + np.arange(n)
            self.spin = np.where(flip, 1 - self.spin, self.spin)
            self.lonely[flip] = 0
        return same

    def act(self, obs: np.ndarray) -> np.ndarray:
        present, rng, bearing, ids = sensed(obs, self.k)
        want = np.full(rng.shape, self.spacing)
        same = np.zeros(rng.shape, dtype=bool)
        if self.square:
            same = self._same_spin(present, ids)
            want = np.where(same, math.sqrt(2.0) * self.spacing, want)
        use = present & (rng <= 1.5 * want) & (rng > 1e-9)
        raw = self.gravity / np.maximum(rng, 1e-9) ** self.power
        # repulsion may exceed the attraction cap, or neighbours pulling from all sides
        # jam pairs of robots together (the clustering failure of plain artificial physics)
        f = np.where(rng > want, np.minimum(raw, self.f_max), -np.minimum(raw, self.repel * self.f_max))
        f = np.where(use, f, 0.0)
        force = np.stack([(f * np.cos(bearing)).sum(-1), (f * np.sin(bearing)).sum(-1)], axis=-1)
        if self.align:
            bond = use & (rng < 1.2 * self.spacing)
            bond &= ~same
            turn = np.where(bond, self.align * np.sin(self.fold * bearing), 0.0)
            force += np.stack([(-turn * np.sin(bearing)).sum(-1), (turn * np.cos(bearing)).sum(-1)], -1)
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
