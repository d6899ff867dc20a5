"""The batched self-assembly arena: s-bots with grippers, LEDs, camera and messages, B worlds at once."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pymunk

from swarmenv.envs.assembly.actions import split_actions
from swarmenv.envs.assembly.config import SBotSwarmConfig
from swarmenv.sensing.camera import CameraCache, camera
from swarmenv.sensing.proximity import ProximityCache, cone_proximity
from swarmenv.sim.batch import WorldBatch, building
from swarmenv.sim.drive import wheel_velocities
from swarmenv.sim.messaging import Links
from swarmenv.sim.sbot import SBots
from swarmenv.sim.seeding import reset_seeds
from swarmenv.sim.support import entity_labels
from swarmenv.sim.world import World

__all__ = ["ACTION_SIZE", "IDLE", "AssemblyCore"]

ACTION_SIZE = 13
"""Wheels (2), gripper (1), LED colours (8), symbol to the newest robot gripping me (1),
symbol to the robot I grip (1)."""
IDLE = np.array([0.0, 0.0, 0.0] + [0.0] * 8 + [-1.0, -1.0])
"""The action that does nothing: tracks still, gripper open, LEDs off, no symbols."""


class AssemblyCore:
    """s-bots growing morphologies around a dark seeding patch, in ``n_worlds`` worlds.

    Actions per robot, ``[B, R, 13]``: left and right track in [−1, 1]; gripper (> 0.5
    closes it: it grips the robot whose ring its tip touches, and stays closed on it;
    ≤ 0.5 opens it); the colour code (0 off, 1 red, 2 green, 3 blue, rounded) of each of
    the 8 LED sectors; a symbol (0..31, rounded; −1 for none) to send to the robot that
    gripped me last, and one to the robot I grip. A robot whose tracks are both at 0 while
    connected lets itself be carried (its tracks only roll).

    Other arenas of s-bots (the terrain) subclass it and override the hooks: ``_world``,
    ``_start``, ``_object_starts``, ``_reset_state``, ``_idle``, ``_track_angle``,
    ``_after_physics``, ``_outcome``, ``_ground``, ``_light``, ``_proximity`` and
    ``_parts``; ``action_size`` is the length of an action (the first 13 entries mean the
    same in every arena).
    """

    action_size = ACTION_SIZE
    """Entries of one robot's action."""
    idle_action = IDLE
    """What replaces the actions of the robots :meth:`_idle` names."""

    def __init__(self, config: SBotSwarmConfig, n_worlds: int = 1) -> None:
        self.config, self.n_worlds, self.n_robots = config, int(n_worlds), config.n_robots
        self._rng = np.random.default_rng()
        self.io: WorldBatch | None = None
        self.t = 0

    # ------------------------------------------------------------------ reset
    def reset(self, seed: int | Sequence[int] | None = None) -> np.ndarray:
        """New starts (around the patch); returns observations ``[B, R, obs_size]``."""
        cfg = self.config
        self.seeds, self._rng = reset_seeds(seed, self.n_worlds, self._rng)
        self.rngs = [np.random.default_rng(s) for s in self.seeds]
        starts = [self._start(rng) for rng in self.rngs]
        dropped = 0 if self.io is None else self.n_worlds
        self.io = None
        self.worlds, self.bots, self.links = [], [], []
        controls = pymunk.Space()
        with building(dropped):
            for _ in range(self.n_worlds):
                w = self._world(controls)
                self.bots.append(SBots(w, cfg.bot, self.n_robots))
                self.links.append(Links(self.n_robots, cfg.bandwidth))
                self.worlds.append(w)
            self.io = WorldBatch(self.worlds)
        xy = np.stack([s[0] for s in starts])
        ang = np.stack([s[1] for s in starts])
        objects = self._object_starts()
        objects = np.broadcast_to(objects, (self.n_worlds, *objects.shape))
        self.io.place(xy, ang, objects, np.zeros(objects.shape[:2]))
        self.received = np.zeros((self.n_worlds, self.n_robots, 2))
        self.t = 0
        self._camera = CameraCache()  # readings of robots round which nothing moved, kept
        self._near = ProximityCache()
        self._grips: np.ndarray | None = None  # the grips :meth:`infos` last counted entities of
        self._pull()
        self._reset_state()
        return self.observe()

    # ----------------------------------------------------------- arena hooks
    def _world(self, controls: pymunk.Space) -> World:
        """One empty world of the arena (robots are added after), its control bodies in ``controls``."""
        cfg = self.config
        return World(cfg.arena, cfg.arena, control_space=controls)

    def _object_starts(self) -> np.ndarray:
        """Start positions ``[K, 2]`` of the arena's objects (the world's blocks): none here."""
        return np.zeros((0, 2))

    def _reset_state(self) -> None:
        """Set up what the arena tracks over an episode (after the worlds are placed)."""

    def _idle(self) -> np.ndarray | None:
        """Robots ``[B, R]`` whose actions are ignored (replaced by ``idle_action``), or None."""
        return None

    def _track_angle(self, act: np.ndarray) -> np.ndarray:
        """World direction ``[B, R]`` in which each robot's tracks drive: its heading."""
        return self.angle

    def _after_physics(self) -> None:
        """Runs after each physics step and the grips' load check, before messages go."""

    def _outcome(self) -> tuple[np.ndarray, np.ndarray]:
        """Rewards ``[B, R]`` and terminated ``[B, R]`` after a step: 0 and never."""
        shape = (self.n_worlds, self.n_robots)
        return np.zeros(shape), np.zeros(shape, dtype=bool)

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
        """Actions ``[B, R, action_size]`` → obs, rewards, terminated, truncated, infos
        (rewards 0 and nobody terminated in the assembly arena)."""
        if self.io is None:
            raise RuntimeError("call reset() before step()")
        if self.t >= self.config.lifetime:
            raise RuntimeError("the episode is over (truncated); call reset() to start anew")
        want = (self.n_worlds, self.n_robots, self.action_size)
        if np.shape(actions) != want:
            raise ValueError(f"actions must have shape {want} (worlds, robots, {self.action_size}), "
                             f"got {np.shape(actions)}")
        act, wheels, grip, leds, to_child, to_parent = split_actions(actions, self._idle(), self.idle_action)
        cfg = self.config
        for b, bots in enumerate(self.bots):
            for i in np.nonzero(~grip[b] & (bots.gripping >= 0))[0]:
                bots.release(int(i))
            for i in np.nonzero(grip[b] & (bots.gripping < 0))[0]:
                bots.grip(int(i), self.pos[b], self.angle[b])
            bots.leds[:] = leds[b]
            linked = (bots.gripping >= 0) | (bots.gripped_by() > 0)
            bots.set_passive(linked & (wheels[b] == 0).all(-1))
        vel, omega = wheel_velocities((wheels + 1.0) / 2.0, self._track_angle(act), cfg.bot.robot)
        self.io.drive(vel, omega)
        self.io.step(cfg.dt, cfg.substeps)
        self.io.read()
        self._pull()
        self.received[:] = 0.0
        for bots in self.bots:
            bots.check_loads(cfg.dt / cfg.substeps)
        self._after_physics()
        for b, (bots, links) in enumerate(zip(self.bots, self.links, strict=True)):
            newest = bots.newest_gripper()
            for i in np.nonzero((to_child[b] >= 0) & (newest >= 0))[0]:
                links.send(int(i), int(newest[i]), [int(to_child[b, i])])
            for i in np.nonzero((to_parent[b] >= 0) & (bots.gripping >= 0))[0]:
                links.send(int(i), int(bots.gripping[i]), [int(to_parent[b, i])])
            if links.busy:
                links.step(cfg.dt, bots.gripping)
            for sender, receiver, symbol in links.drain():
                channel = 0 if sender == bots.gripping[receiver] else 1
                self.received[b, receiver, channel] = symbol + 1
        self.t += 1
        rewards, terminated = self._outcome()
        truncated = np.full(want[:2], self.t >= cfg.lifetime)
        return self.observe(), rewards, terminated, truncated, self.infos()

    # ------------------------------------------------------------- read-outs
    def observe(self) -> np.ndarray:
        """Observations ``[B, R, obs_size]`` (float32): ground (front, back, left, right:
        1 on the dark patch), light (cos, sin of its bearing), proximity (8 sectors, 1 at
        contact, 0 beyond range), camera (closest lit sectors: present, range, bearing,
        colour), gripper (gripping, robots gripping me), received (symbol + 1 from the robot
        I grip, from those gripping me; 0 for none this step), symbols still to send."""
        parts = [np.asarray(p).reshape(*self.pos.shape[:2], -1) for p in self._parts()]
        out = np.empty((*self.pos.shape[:2], sum(p.shape[-1] for p in parts)), dtype=np.float32)
        at = 0
        for p in parts:  # each cast as it is copied in: no float32 copy of each part first
            out[..., at:at + p.shape[-1]] = p
            at += p.shape[-1]
        return out

    def _ground(self) -> np.ndarray:
        """The four ground sensors ``[B, R, 4]`` (front, back, left, right): 1 over the patch."""
        cfg = self.config
        centre = cfg.arena / 2
        ground_at = self.angle[..., None] + np.array([0.0, np.pi, np.pi / 2, -np.pi / 2])
        pts = self.pos[..., None, :] + 0.8 * cfg.bot.radius * np.stack([np.cos(ground_at),
                                                                        np.sin(ground_at)], -1)
        return (np.abs(pts - centre) <= cfg.patch / 2).all(-1)

    def _light(self) -> np.ndarray:
        """Cos and sin ``[B, R, 2]`` of the light's bearing: it is far off along +x."""
        return np.stack([np.cos(-self.angle), np.sin(-self.angle)], -1)

    def _proximity(self) -> np.ndarray:
        """The 8 proximity cones ``[B, R, 8]``: other robots and the square arena's walls."""
        cfg = self.config
        return cone_proximity(self.pos, self.angle, cfg.bot.radius, cfg.proximity_range, cfg.arena,
                              wall_inset=self.worlds[0].wall_thickness, cache=self._near)

    def _parts(self) -> list[np.ndarray]:
        """The observation's parts ``[B, R, ...]``, in order (see :meth:`observe`)."""
        cfg = self.config
        r = cfg.bot.radius
        leds = np.stack([bots.leds for bots in self.bots])
        if cfg.camera_noise > 0:  # each world's noise from its own stream
            cam = np.concatenate([camera(self.pos[b:b + 1], self.angle[b:b + 1], leds[b:b + 1], r,
                                         cfg.camera_view, cfg.camera_seen, cfg.camera_noise, rng)
                                  for b, rng in enumerate(self.rngs)])
        else:
            cam = camera(self.pos, self.angle, leds, r, cfg.camera_view, cfg.camera_seen, cache=self._camera)
        grip = np.stack([np.stack([bots.gripping >= 0, bots.gripped_by()], -1) for bots in self.bots])
        pending = np.stack([links.pending_counts() for links in self.links])
        return [self._ground(), self._light(), self._proximity(), cam.reshape(*cam.shape[:2], -1),
                grip, self.received, pending[..., None]]

    def graph(self, world: int = 0) -> list[list]:
        """World ``world``'s connections as ``[gripping_robot, gripped_robot, slot]``."""
        return self.bots[world].graph()

    def infos(self) -> dict[str, np.ndarray]:
        """Per-world counts: connections, entities of two or more, connections broken."""
        gripping = np.stack([b.gripping for b in self.bots])
        if self._grips is None or not np.array_equal(gripping, self._grips):  # grips change seldom
            labels = entity_labels(gripping, np.ones(gripping.shape, dtype=bool)).ravel()
            big = np.flatnonzero(np.bincount(labels, minlength=labels.size) > 1)  # labels are flat indices
            self._grips, self._entities = gripping, np.bincount(big // self.n_robots, minlength=self.n_worlds)
        return {"connections": (gripping >= 0).sum(1),
                "entities": self._entities.copy(),
                "broken": np.array([b.broken for b in self.bots]),
                "step": np.full(self.n_worlds, self.t)}
