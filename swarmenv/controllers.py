"""Baseline controllers (forward, random, reactive) and a batched lifetime runner for any controller.

A controller is anything with ``act(obs[B, R, I]) -> actions[B, R, 2]``; ``reset(n_worlds)``
is called, if present, at the start of every lifetime.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from swarmenv.morphologies import Morphology, get

__all__ = ["BASELINES", "Controller", "Forward", "Random", "Reactive", "Rollout", "make_baseline",
           "run_lifetimes"]


class Controller(Protocol):
    """What the batched face needs from a controller."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Wheel outputs ``[B, R, 2]`` in [0, 1] for observations ``[B, R, I]``."""
        ...


class Forward:
    """Both wheels at full drive, no sensing."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.ones((*obs.shape[:2], 2))


class Random:
    """Uniform random wheel outputs, from its own seeded generator."""

    def __init__(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(seed)

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.rng.random((*obs.shape[:2], 2))


def _block_signal(obs: np.ndarray, types: np.ndarray) -> np.ndarray:
    """How strongly each sensor reports a free block worth pushing, in [0, 1]."""
    sig = np.zeros_like(obs, dtype=np.float64)
    for name, fn in (
        ("colour_proximity", lambda v: v),
        ("sector", lambda v: v),
        ("colour_ranged", lambda v: ((v > 0.05) & (v < 0.7)).astype(float)),
        # a camera value below 1 means a seen block still needs robots: go and help
        ("camera", lambda v: np.where(v > 0, 1.0 - 0.5 * v, 0.0)),
    ):
        idx = types == name
        if idx.any():
            sig[..., idx] = fn(obs[..., idx])
    return sig


class Reactive:
    """Hand-written reactive behaviour: turn toward the closest free block seen, then push.

    Block-seeing sensors (colour proximity, sector detectors, block codes of the colour
    ranged sensor, the camera) pull the robot toward their bearing; with nothing in sight
    the robot wanders on a wide arc. Works for any morphology; all of it is array maths.
    """

    def __init__(self, morphology: int | str | Morphology, gain: float = 2.0,
                 wander_turn: float = 0.15) -> None:
        m = get(morphology)
        self.types = np.array([s.type for s in m.sensors])
        bearing = np.radians([s.bearing for s in m.sensors])
        self.sin, self.cos = np.sin(bearing), np.cos(bearing)
        self.gain = gain
        self.wander_turn = wander_turn
        if not np.isin(self.types, ["colour_proximity", "sector", "colour_ranged", "camera"]).any():
            raise ValueError(f"morphology {m.name!r} has no sensor that sees blocks; the reactive "
                             "baseline needs colour_proximity, sector, colour_ranged or camera")

    def act(self, obs: np.ndarray) -> np.ndarray:
        sig = _block_signal(obs, self.types)
        total = sig.sum(axis=-1)
        seen = total > 0
        turn = np.where(seen, (sig @ self.sin) / np.maximum(total, 1e-9), self.wander_turn)
        ahead = np.where(seen, (sig @ self.cos) / np.maximum(total, 1e-9), 1.0)
        fwd = np.clip(0.5 + 0.5 * ahead, 0.0, 1.0)
        left = np.clip(fwd - self.gain * turn * 0.5, 0.0, 1.0)
        right = np.clip(fwd + self.gain * turn * 0.5, 0.0, 1.0)
        return 0.5 + 0.5 * np.stack((left, right), axis=-1)


BASELINES = ("forward", "random", "reactive")


def make_baseline(name: str, morphology: int | str | Morphology = 3,
                  seed: int | None = None) -> Controller:
    """A baseline controller by name: ``forward``, ``random`` or ``reactive``."""
    if name == "forward":
        return Forward()
    if name == "random":
        return Random(seed)
    if name == "reactive":
        return Reactive(morphology)
    raise ValueError(f"unknown baseline {name!r}; valid: {', '.join(BASELINES)}")


@dataclass(frozen=True)
class Rollout:
    """Results of lifetimes run on the batched face."""

    fitness: np.ndarray
    """Final team fitness of each lifetime ``[B]``."""
    counts: np.ndarray
    """Blocks of each type in zones at the end ``[B, 3]``."""
    seeds: list
    """Layout seed of each lifetime."""


def run_lifetimes(env, controller: Controller, seed: int | list[int] | None = None,
                  steps: int | None = None) -> Rollout:
    """Run one lifetime in every world of a batched env (``steps`` defaults to the lifetime)."""
    obs = env.reset(seed=seed)
    if hasattr(controller, "reset"):
        controller.reset(env.n_worlds)
    steps = env.config.lifetime if steps is None else min(steps, env.config.lifetime)
    for _ in range(steps):
        obs, *_ = env.step(controller.act(obs))
    return Rollout(env.fitness(), env.counts(), list(env.core.seeds))
