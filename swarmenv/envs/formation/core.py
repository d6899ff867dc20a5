"""The batched formation task: holonomic robots sensing neighbours' range and bearing, B worlds at once."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pymunk

from swarmenv.envs.formation.config import FormationConfig
from swarmenv.envs.formation.shapes import CHAINS, LATTICE_ANGLE, angle_error, chain_match, nn_error, pairwise
from swarmenv.sensing.range_bearing import range_bearing
from swarmenv.sim.batch import WorldBatch, building
from swarmenv.sim.seeding import reset_seeds
from swarmenv.sim.world import RobotSpec, World

__all__ = ["FormationCore"]

_PARK = -1.0e4  # where robots that dropped out wait, far from everything


def _connected(points: np.ndarray, radius: float) -> bool:
    near = np.linalg.norm(points[:, None] - points[None], axis=-1) <= radius
    seen = np.zeros(len(points), dtype=bool)
    seen[0] = True
    frontier = seen.copy()
    while frontier.any():
        frontier = near[frontier].any(axis=0) & ~seen
        seen |= frontier
    return bool(seen.all())


class FormationCore:
    """Formation control in ``n_worlds`` worlds (docs/formations.md).

    Observations per robot: its own id (−1 in the rows of robots that dropped out), then for
    the ``max_neighbours`` closest neighbours within the sensing radius (present, range,
    bearing, id), then the goal and the nearest obstacle as (present, range, bearing).
    Bearings are in the shared world frame (the formation heads along +x), ranges in metres.
    Actions are velocities in units of v_max.
    """

    def __init__(self, config: FormationConfig, n_worlds: int = 1) -> None:
        self.config = config
        self.n_worlds = int(n_worlds)
        self.n_robots = config.n_robots
        self.spec = RobotSpec(config.robot_radius, config.robot_mass, config.v_max,
                              2 * config.robot_radius, config.robot_force)
        self.chain = config.formation in CHAINS
        self._rng = np.random.default_rng()
        self.io: WorldBatch | None = None
        self.t = 0

    # ------------------------------------------------------------------ reset
    def reset(self, seed: int | Sequence[int] | None = None) -> np.ndarray:
        """New random starts; returns observations ``[B, R, obs_size]``."""
        cfg = self.config
        self.seeds, self._rng = reset_seeds(seed, self.n_worlds, self._rng)
        self.rngs = [np.random.default_rng(s) for s in self.seeds]
        centre = cfg.arena_side / 2
        starts = np.stack([self._start(rng) for rng in self.rngs]) + centre
        dropped = 0 if self.io is None else self.n_worlds
        self.io = None
        controls = pymunk.Space()
        worlds = []
        with building(dropped):
            for _ in range(self.n_worlds):
                w = World(cfg.arena_side, cfg.arena_side, control_space=controls, walls=cfg.walls)
                for x, y, r in cfg.obstacles:
                    w.add_obstacle((centre + x, centre + y), r)
                w.add_robots(self.spec, self.n_robots)
                worlds.append(w)
            self.io = WorldBatch(worlds)
        zeros = np.zeros((self.n_worlds, self.n_robots))
        self.io.place(starts, zeros, np.zeros((self.n_worlds, 0, 2)), np.zeros((self.n_worlds, 0)))
        self.active = np.ones((self.n_worlds, self.n_robots), dtype=bool)
        self._was_active = self.active.copy()
        self.distance = np.zeros((self.n_worlds, self.n_robots))
        self.formed_at = np.full(self.n_worlds, -1)
        self.formed_steps = np.zeros(self.n_worlds, dtype=np.int64)
        self.t = 0
        self._pull()
        return self.observe()

    def _start(self, rng: np.random.Generator) -> np.ndarray:
        """Uniform starts without overlap; with ``connected_start``, redrawn until every robot
        can reach every other through sensed neighbours (formation control needs that)."""
        cfg = self.config
        for _ in range(1000):
            out = self._scatter(rng)
            if not cfg.connected_start or _connected(out, cfg.sensing):
                return out
        raise ValueError("could not draw a connected start; lower start_density or raise "
                         "sensing_radius")

    def _scatter(self, rng: np.random.Generator) -> np.ndarray:
        cfg = self.config
        side = cfg.start_side
        gap = 2 * cfg.robot_radius + 0.05
        out = np.empty((self.n_robots, 2))
        k = 0
        while k < self.n_robots:
            p = rng.uniform(-side / 2, side / 2, 2)
            if k == 0 or np.min(np.hypot(*(out[:k] - p).T)) >= gap:
                out[k] = p
                k += 1
        return out

    def _pull(self) -> None:
        rob = self.io.robots()
        self.pos = rob[..., WorldBatch.fields["pos"]]

    # ------------------------------------------------------------------- step
    def remove(self, world: int, robot: int) -> None:
        """Robot ``robot`` of world ``world`` leaves the swarm for good."""
        if not self.active[world, robot]:
            return
        self.active[world, robot] = False
        self.io.worlds[world].retire_robot(robot, (_PARK - 10.0 * robot, _PARK))
        self.io.read_world(world)
        self._pull()

    def step(self, actions: np.ndarray):
        """Velocities ``[B, R, 2]`` in units of v_max (norm clipped to 1) → obs, rewards,
        terminated (robots that dropped out), truncated, infos."""
        if self.io is None:
            raise RuntimeError("call reset() before step()")
        if self.t >= self.config.lifetime:
            raise RuntimeError("the episode is over (truncated); call reset() to start anew")
        act = np.array(actions, dtype=np.float64)
        want = (self.n_worlds, self.n_robots, 2)
        if act.shape != want:
            raise ValueError(f"actions must have shape {want} (worlds, robots, vx/vy), got {act.shape}")
        if not np.isfinite(act).all():
            w, r, _ = np.argwhere(~np.isfinite(act))[0]
            raise ValueError(f"action of world {w} robot {r} is {act[w, r].tolist()}: velocities "
                             "must be finite (norms above 1 are clipped)")
        norm = np.linalg.norm(act, axis=-1, keepdims=True)
        act = np.where(norm > 1.0, act / np.maximum(norm, 1e-12), act)
        act[~self.active] = 0.0
        before = self.pos.copy()
        self.io.drive(act * self.config.v_max, np.zeros(want[:2]))
        self.io.step(self.config.dt)
        self.io.read()
        self._pull()
        self.t += 1
        moved = np.linalg.norm(self.pos - before, axis=-1)
        self.distance += np.where(self.active, moved, 0.0)
        for step, robot in self.config.dropouts:
            if step == self.t:
                for b in range(self.n_worlds):
                    self.remove(b, robot)
        # robots gone since the last step (scheduled or removed by hand) terminate
        dropped = self._was_active & ~self.active
        self._was_active = self.active.copy()
        infos = self.metrics(update=True)
        reward = np.repeat(-infos["error"][:, None], self.n_robots, axis=1)
        truncated = np.full(want[:2], self.t >= self.config.lifetime)
        return self.observe(), reward, dropped, truncated, infos

    # ------------------------------------------------------------- read-outs
    def observe(self) -> np.ndarray:
        """Observations ``[B, R, obs_size]`` (float32)."""
        cfg = self.config
        b, n, k = self.n_worlds, self.n_robots, cfg.max_neighbours
        present, r_k, b_k, ids = range_bearing(self.pos, self.active, k, cfg.sensing, self.rngs,
                                               cfg.range_noise, cfg.bearing_noise)
        obs = np.zeros((b, n, cfg.obs_size), dtype=np.float32)
        obs[..., 0] = np.arange(n)
        nb = np.stack([present, r_k, b_k, ids], axis=-1).reshape(b, n, -1)
        obs[..., 1:1 + nb.shape[2]] = nb
        centre = cfg.arena_side / 2
        base = 1 + 4 * k
        if cfg.goal is not None:
            g = np.array(cfg.goal) + centre - self.pos
            obs[..., base] = 1.0
            obs[..., base + 1] = np.linalg.norm(g, axis=-1)
            obs[..., base + 2] = np.arctan2(g[..., 1], g[..., 0])
        if cfg.obstacles:
            ob = np.array(cfg.obstacles)
            v = ob[None, None, :, :2] + centre - self.pos[:, :, None, :]
            surf = np.linalg.norm(v, axis=-1) - ob[None, None, :, 2] - cfg.robot_radius
            near = np.argmin(surf, axis=2)
            d = np.take_along_axis(surf, near[..., None], axis=2)[..., 0]
            vv = np.take_along_axis(v, near[..., None, None].repeat(2, axis=-1), axis=2)[:, :, 0]
            seen = d <= cfg.sensing
            obs[..., base + 3] = seen
            obs[..., base + 4] = np.where(seen, np.maximum(d, 0.0), 0.0)
            obs[..., base + 5] = np.where(seen, np.arctan2(vv[..., 1], vv[..., 0]), 0.0)
        obs[~self.active] = 0.0
        obs[~self.active, 0] = -1.0  # the rows of robots that dropped out
        return obs

    def metrics(self, update: bool = False) -> dict[str, np.ndarray]:
        """Per-world formation metrics (docs/formations.md); ``update`` books this step's
        'formed' state into ``formed_at`` and the in-formation share (once a step)."""
        cfg = self.config
        d = pairwise(self.pos, self.active)
        out = {"nn_error": nn_error(self.pos, self.active, cfg.spacing, d=d)}
        if self.chain:
            out["chain_error"], out["worst_error"] = chain_match(self.pos, self.active,
                                                                 cfg.formation, cfg.spacing)
            out["error"] = out["chain_error"]
            # the mean alone would count 100 robots formed with one still 10 R away
            out["formed"] = (out["chain_error"] < cfg.formed_error) & (out["worst_error"] < cfg.formed_worst)
        else:
            out["angle_error"] = angle_error(self.pos, self.active, cfg.spacing,
                                             LATTICE_ANGLE[cfg.formation], d=d)
            out["error"] = out["nn_error"]
            out["formed"] = (out["nn_error"] < cfg.formed_error) & (out["angle_error"] < cfg.formed_angle)
        if update:
            self.formed_at = np.where((self.formed_at < 0) & out["formed"], self.t, self.formed_at)
            self.formed_steps += (self.formed_at >= 0) & out["formed"]
        since = np.maximum(self.t - self.formed_at + 1, 1)
        out["in_formation"] = np.where(self.formed_at >= 0, self.formed_steps / since, 0.0)
        out["formed_at"] = self.formed_at.copy()
        out["distance"] = self.distance.sum(axis=1) / np.maximum(self.active.sum(axis=1), 1)
        out["active"] = self.active.sum(axis=1)
        out["step"] = np.full(self.n_worlds, self.t)
        return out
