"""The batched self-assembly arena: s-bots with grippers, LEDs, camera and messages, B worlds at once."""

from __future__ import annotations

import gc
import math
from collections.abc import Sequence

import numpy as np
import pymunk

from swarmenv.envs.assembly.config import AssemblyConfig
from swarmenv.sensing.camera import camera
from swarmenv.sensing.proximity import binned_proximity
from swarmenv.sim.batch import WorldBatch
from swarmenv.sim.drive import wheel_velocities
from swarmenv.sim.messaging import Links
from swarmenv.sim.sbot import SBots
from swarmenv.sim.seeding import reset_seeds
from swarmenv.sim.world import World

__all__ = ["ACTION_SIZE", "AssemblyCore"]

ACTION_SIZE = 13
"""Wheels (2), gripper (1), LED colours (8), symbol to the newest robot gripping me (1),
symbol to the robot I grip (1)."""


class AssemblyCore:
    """s-bots growing morphologies around a dark seeding patch, in ``n_worlds`` worlds.

    Actions per robot, ``[B, R, 13]``: left and right track in [−1, 1]; gripper (> 0.5
    closes it: it grips the robot whose ring its tip touches, and stays closed on it;
    ≤ 0.5 opens it); the colour code (0 off, 1 red, 2 green, 3 blue, rounded) of each of
    the 8 LED sectors; a symbol (0..31, rounded; −1 for none) to send to the robot that
    gripped me last, and one to the robot I grip. A robot whose tracks are both at 0 while
    connected lets itself be carried (its tracks only roll).
    """

    def __init__(self, config: AssemblyConfig, n_worlds: int = 1) -> None:
        self.config, self.n_worlds, self.n_robots = config, int(n_worlds), config.n_robots
        self._rng = np.random.default_rng()
        self.io: WorldBatch | None = None
        self.t = 0

    # ------------------------------------------------------------------ reset
    def reset(self, seed: int | Sequence[int] | None = None) -> np.ndarray:
        """New starts around the patch; returns observations ``[B, R, obs_size]``."""
        cfg = self.config
        self.seeds, self._rng = reset_seeds(seed, self.n_worlds, self._rng)
        self.rngs = [np.random.default_rng(s) for s in self.seeds]
        starts = [self._start(rng) for rng in self.rngs]
        self.io = None
        gc.collect()
        controls = pymunk.Space()
        self.worlds, self.bots, self.links = [], [], []
        for _ in range(self.n_worlds):
            w = World(cfg.arena, cfg.arena, control_space=controls)
            self.bots.append(SBots(w, cfg.bot, self.n_robots))
            self.links.append(Links(self.n_robots, cfg.bandwidth))
            self.worlds.append(w)
        self.io = WorldBatch(self.worlds)
        xy = np.stack([s[0] for s in starts])
        ang = np.stack([s[1] for s in starts])
        self.io.place(xy, ang, np.zeros((self.n_worlds, 0, 2)), np.zeros((self.n_worlds, 0)))
        self.received = np.zeros((self.n_worlds, self.n_robots, 2))
        self.t = 0
        self._pull()
        return self.observe()

    def _start(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Positions in a ring round the patch, apart from each other, facing the patch."""
        cfg = self.config
        near, far = cfg.start_ring
        centre = cfg.arena / 2
        gap = 2 * cfg.bot.radius + 0.04
        xy = np.empty((self.n_robots, 2))
        for k in range(self.n_robots):
            for _ in range(10000):
                r, a = rng.uniform(near, far), rng.uniform(-math.pi, math.pi)
                p = centre + r * np.array([math.cos(a), math.sin(a)])
                if k == 0 or np.min(np.linalg.norm(xy[:k] - p, axis=1)) >= gap:
                    xy[k] = p
                    break
            else:
                raise ValueError(f"no room for {self.n_robots} robots {near:g} to {far:g} m from the patch "
                                 f"(start_ring); widen it or use fewer robots")
        to_patch = np.arctan2(centre - xy[:, 1], centre - xy[:, 0])
        return xy, to_patch + cfg.heading_noise * rng.standard_normal(self.n_robots)

    def _pull(self) -> None:
        rob = self.io.robots()
        self.pos = rob[..., WorldBatch.fields["pos"]]
        self.angle = rob[..., WorldBatch.fields["angle"]]

    # ------------------------------------------------------------------- step
    def step(self, actions: np.ndarray):
        """Actions ``[B, R, 13]`` → obs, rewards (0), terminated, truncated, infos."""
        if self.io is None:
            raise RuntimeError("call reset() before step()")
        if self.t >= self.config.lifetime:
            raise RuntimeError("the episode is over (truncated); call reset() to start anew")
        act = np.array(actions, dtype=np.float64)
        want = (self.n_worlds, self.n_robots, ACTION_SIZE)
        if act.shape != want:
            raise ValueError(f"actions must have shape {want} (worlds, robots, 13), got {act.shape}")
        if not np.isfinite(act).all():
            w, r, c = np.argwhere(~np.isfinite(act))[0]
            raise ValueError(f"action {c} of world {w} robot {r} is {act[w, r, c]}: actions must be finite")
        cfg = self.config
        wheels = np.clip(act[..., 0:2], -1.0, 1.0)
        grip = act[..., 2] > 0.5
        leds = np.clip(np.rint(act[..., 3:11]), 0, 3).astype(np.int8)
        to_child = np.clip(np.rint(act[..., 11]), -1, 31).astype(np.int64)
        to_parent = np.clip(np.rint(act[..., 12]), -1, 31).astype(np.int64)
        for b, bots in enumerate(self.bots):
            for i in np.nonzero(~grip[b] & (bots.gripping >= 0))[0]:
                bots.release(int(i))
            for i in np.nonzero(grip[b] & (bots.gripping < 0))[0]:
                bots.grip(int(i), self.pos[b], self.angle[b])
            bots.leds[:] = leds[b]
            linked = (bots.gripping >= 0) | (bots.gripped_by() > 0)
            bots.set_passive(linked & (wheels[b] == 0).all(-1))
        vel, omega = wheel_velocities((wheels + 1.0) / 2.0, self.angle, cfg.bot.robot)
        self.io.drive(vel, omega)
        self.io.step(cfg.dt, cfg.substeps)
        self.io.read()
        self._pull()
        self.received[:] = 0.0
        for b, (bots, links) in enumerate(zip(self.bots, self.links, strict=True)):
            bots.check_loads(cfg.dt / cfg.substeps)
            newest = bots.newest_gripper()
            for i in np.nonzero((to_child[b] >= 0) & (newest >= 0))[0]:
                links.send(int(i), int(newest[i]), [int(to_child[b, i])])
            for i in np.nonzero((to_parent[b] >= 0) & (bots.gripping >= 0))[0]:
                links.send(int(i), int(bots.gripping[i]), [int(to_parent[b, i])])
            links.step(cfg.dt, bots.pairs())
            for sender, receiver, symbol in links.drain():
                channel = 0 if sender == bots.gripping[receiver] else 1
                self.received[b, receiver, channel] = symbol + 1
        self.t += 1
        shape = want[:2]
        truncated = np.full(shape, self.t >= cfg.lifetime)
        return self.observe(), np.zeros(shape), np.zeros(shape, dtype=bool), truncated, self.infos()

    # ------------------------------------------------------------- read-outs
    def observe(self) -> np.ndarray:
        """Observations ``[B, R, obs_size]`` (float32): ground (front, back, left, right:
        1 on the dark patch), light (cos, sin of its bearing), proximity (8 sectors, 1 at
        contact, 0 beyond range), camera (closest lit sectors: present, range, bearing,
        colour), gripper (gripping, robots gripping me), received (symbol + 1 from the robot
        I grip, from those gripping me; 0 for none this step), symbols still to send."""
        cfg = self.config
        r = cfg.bot.radius
        centre = cfg.arena / 2
        ground_at = self.angle[..., None] + np.array([0.0, np.pi, np.pi / 2, -np.pi / 2])
        pts = self.pos[..., None, :] + 0.8 * r * np.stack([np.cos(ground_at), np.sin(ground_at)], -1)
        ground = (np.abs(pts - centre) <= cfg.patch / 2).all(-1)
        light = np.stack([np.cos(-self.angle), np.sin(-self.angle)], -1)  # the light is far off along +x
        # the binned ring, not the exact cone sensor: the interpreter's thresholds are tuned
        # to it, and swapping it changes the morphology success rates
        prox = binned_proximity(self.pos, self.angle, r, cfg.proximity_range, cfg.arena)
        leds = np.stack([bots.leds for bots in self.bots])
        if cfg.camera_noise > 0:  # each world's noise from its own stream
            cam = np.concatenate([camera(self.pos[b:b + 1], self.angle[b:b + 1], leds[b:b + 1], r,
                                         cfg.camera_view, cfg.camera_seen, cfg.camera_noise, rng)
                                  for b, rng in enumerate(self.rngs)])
        else:
            cam = camera(self.pos, self.angle, leds, r, cfg.camera_view, cfg.camera_seen)
        grip = np.stack([np.stack([bots.gripping >= 0, bots.gripped_by()], -1) for bots in self.bots])
        pending = np.array([links.pending_counts() for links in self.links])
        parts = [ground, light, prox, cam.reshape(*cam.shape[:2], -1), grip, self.received,
                 pending[..., None]]
        return np.concatenate([np.asarray(p, dtype=np.float32).reshape(*self.pos.shape[:2], -1)
                               for p in parts], axis=-1)

    def graph(self, world: int = 0) -> list[list]:
        """World ``world``'s connections as ``[gripping_robot, gripped_robot, slot]``."""
        return self.bots[world].graph()

    def infos(self) -> dict[str, np.ndarray]:
        """Per-world counts: connections, entities of two or more, connections broken."""
        return {"connections": np.array([int((b.gripping >= 0).sum()) for b in self.bots]),
                "entities": np.array([sum(len(e) > 1 for e in b.entities()) for b in self.bots]),
                "broken": np.array([b.broken for b in self.bots]),
                "step": np.full(self.n_worlds, self.t)}
