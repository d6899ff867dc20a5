"""The batched construction task: B worlds stepped together, observations as [B, R, I] arrays."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pymunk
import pymunk.batch as pb

from swarmenv.envs.construction.blocks import (
    LOCAL_NORMALS,
    overlap_depth,
    shares_side,
    square_gap,
    square_gaps,
)
from swarmenv.envs.construction.config import ConstructionConfig
from swarmenv.envs.construction.layout import Layout, sample_layout
from swarmenv.envs.construction.schema import side_of, side_table
from swarmenv.morphologies import Morphology, get
from swarmenv.sensing.sensors import Scene, SensorBank
from swarmenv.sim.batch import WorldBatch, building, check_threads
from swarmenv.sim.drive import wheel_velocities
from swarmenv.sim.seeding import reset_seeds
from swarmenv.sim.world import World

__all__ = ["ConstructionCore"]

FREE, ZONE = 1, 2
_FLUSH = 1e-6
"""Overlap (as a fraction of the block size) below which two squares count as flush, not overlapping."""


class ConstructionCore:
    """Collective construction in ``n_worlds`` worlds at once (docs/construction.md).

    State lives in numpy arrays over worlds, robots and blocks; pymunk does the physics,
    read and driven through :class:`swarmenv.sim.batch.WorldBatch`. Block attachment,
    connection and zone bookkeeping act only on the few robots and blocks where an event
    happens, found with array masks.
    """

    def __init__(self, config: ConstructionConfig, morphology: int | str | Morphology = 3,
                 n_worlds: int = 1, threads: int = 1) -> None:
        if not isinstance(n_worlds, (int, np.integer)) or n_worlds < 1:
            raise ValueError(f"n_worlds must be a positive integer, got {n_worlds!r}")
        self.threads = check_threads(threads)  # now, not at the first reset that builds worlds
        self.config = config
        self.morphology = get(morphology)
        self.n_worlds = int(n_worlds)
        self.n_robots = config.n_robots
        self.n_blocks = config.n_blocks
        self.sensors = SensorBank(self.morphology, config.sensing)
        self.accepts = side_table(config.schema)
        self.robot_spec = config.robot
        self._rng = np.random.default_rng()
        self._backoff_steps = round(config.backoff / config.dt)
        self.weights = np.array(config.type_weights, dtype=np.float64)
        self.io: WorldBatch | None = None
        self.t = 0

    # ------------------------------------------------------------------ reset
    def reset(self, seed: int | Sequence[int] | None = None,
              layouts: Sequence[Layout] | None = None) -> np.ndarray:
        """Start new lifetimes; returns observations ``[B, R, I]``.

        Layouts are random, from one seed per world (an int seed is spread over the
        worlds), unless ``layouts`` gives one hand-made :class:`Layout` per world.
        """
        cfg = self.config
        if layouts is not None:
            layouts = [self._check_layout(lay) for lay in layouts]
            if len(layouts) != self.n_worlds:
                raise ValueError(f"got {len(layouts)} layouts for {self.n_worlds} worlds")
            self.seeds = [None] * self.n_worlds
        else:
            self.seeds, self._rng = reset_seeds(seed, self.n_worlds, self._rng)
            layouts = [sample_layout(cfg, np.random.default_rng(s)) for s in self.seeds]
        controls = pymunk.Space()  # shared by the worlds: one bulk call drives every robot
        dropped = 0 if self.io is None else self.n_worlds
        self.io = self.joints = None
        with building(dropped):
            self.io = WorldBatch([self._build(lay, controls) for lay in layouts], self.threads)
        stack = lambda name: np.stack([getattr(lay, name) for lay in layouts])  # noqa: E731
        self.io.place(stack("robot_xy"), stack("robot_angle"), stack("block_xy"),
                      stack("block_angle"))
        b, r, k = self.n_worlds, self.n_robots, self.n_blocks
        self.block_type = np.stack([lay.block_type for lay in layouts]).astype(np.int8)
        self.block_need = np.asarray(cfg.needs, dtype=np.int32)[self.block_type]
        self._totals = np.stack([(self.block_type == t).sum(axis=1) for t in range(3)], axis=1)
        self._in_zone = np.zeros((b, 3), dtype=np.int64)  # kept up to date by _join
        self._zone_count = np.zeros(b, dtype=np.int64)
        self.block_state = np.full((b, k), FREE, dtype=np.int8)
        self.block_zone = np.full((b, k), -1, dtype=np.int64)
        self.block_attached = np.zeros((b, k), dtype=np.int32)
        self.block_side = np.full((b, k), -1, dtype=np.int8)
        self.robot_block = np.full((b, r), -1, dtype=np.int64)
        self.attach_timer = np.zeros((b, r))
        self.backoff_left = np.zeros((b, r), dtype=np.int64)
        self.robot_active = np.ones((b, r), dtype=bool)
        self.joints: list[dict[int, object]] = [{} for _ in range(b)]
        self.touched = np.zeros((b, r, k), dtype=bool)
        self.joined_full = np.zeros((b, k), dtype=bool)  # connected while pushed by its quota
        self.pushers = np.zeros((b, k), dtype=np.int32)
        if not cfg.attach:
            self._ids = [self._id_table(w) for w in self.io.worlds]
        self.t = 0
        self.io.read()
        self._pull()
        self._fitness = self.fitness()
        return self._observe_and_attach()

    def _check_layout(self, layout: Layout) -> Layout:
        cfg = self.config
        want = {"robot_xy": (cfg.n_robots, 2), "robot_angle": (cfg.n_robots,),
                "block_xy": (cfg.n_blocks, 2), "block_angle": (cfg.n_blocks,),
                "block_type": (cfg.n_blocks,)}
        for name, shape in want.items():
            got = np.shape(getattr(layout, name))
            if got != shape:
                raise ValueError(f"layout.{name} has shape {got}; this config needs {shape}")
        return layout

    def _build(self, layout: Layout, controls: pymunk.Space) -> World:
        cfg = self.config
        world = World(cfg.width, cfg.height, iterations=cfg.solver_iterations,
                      wall_thickness=cfg.wall_radius, control_space=controls)
        # poses are set for all worlds at once afterwards
        force = [(cfg.needs[t] - cfg.friction_margin) * cfg.robot_force for t in layout.block_type]
        world.add_blocks(cfg.block_size, cfg.block_mass, force, [f * cfg.friction_torque_arm for f in force])
        world.add_robots(self.robot_spec, len(layout.robot_xy))
        return world

    @staticmethod
    def _id_table(world: World) -> tuple[np.ndarray, np.ndarray]:
        ids = np.array([b.id for b in world.robots + world.blocks], dtype=np.uintp)
        order = np.argsort(ids)
        return ids[order], order

    def _pull(self) -> None:
        rob, blk = self.io.robots(), self.io.blocks()
        f = WorldBatch.fields
        self.robot_xy = rob[..., f["pos"]]
        self.robot_angle = rob[..., f["angle"]]
        self.block_xy = blk[..., f["pos"]]
        self.block_angle = blk[..., f["angle"]]

    # ------------------------------------------------------------------- step
    def step(self, actions: np.ndarray):
        """Advance every world by one step.

        ``actions[B, R, 2]`` are the left and right wheel outputs in [0, 1] (clipped);
        returns ``obs[B, R, I], rewards[B, R], terminated[B, R], truncated[B, R], infos``.
        """
        if self.io is None:
            raise RuntimeError("call reset() before step()")
        if self.t >= self.config.lifetime:
            raise RuntimeError("the lifetime is over (truncated); call reset() to start anew")
        act = self._check_actions(actions)
        backing = self.backoff_left > 0
        act[backing] = 0.0  # full reverse while backing off
        self.backoff_left[backing] -= 1
        vel, omega = wheel_velocities(act, self.robot_angle, self.robot_spec)
        self.io.drive(vel, omega)
        self.io.step(self.config.dt, self.config.substeps, read=True)
        self._pull()
        self.t += 1
        if not self.config.attach:
            self.pushers = self._pushing(vel)
        self._connect()
        # robots attach after the connections, from contacts found by the sensing pass
        obs = self._observe_and_attach()
        fit = self.fitness()
        reward = np.repeat((fit - self._fitness)[:, None], self.n_robots, axis=1)
        self._fitness = fit
        shape = (self.n_worlds, self.n_robots)
        terminated = np.zeros(shape, dtype=bool)
        truncated = np.full(shape, self.t >= self.config.lifetime)
        return obs, reward, terminated, truncated, self.infos()

    def _check_actions(self, actions: np.ndarray) -> np.ndarray:
        act = np.array(actions, dtype=np.float64)
        want = (self.n_worlds, self.n_robots, 2)
        if act.shape != want:
            raise ValueError(f"actions must have shape {want} (worlds, robots, wheels), "
                             f"got {act.shape}")
        bad = ~np.isfinite(act)
        if bad.any():
            w, r, _ = np.argwhere(bad)[0]
            raise ValueError(
                f"action of world {w} robot {r} is {act[w, r].tolist()}: wheel outputs must "
                "be finite numbers in [0, 1] (out-of-range values are clipped, NaN is an error)"
            )
        return np.clip(act, 0.0, 1.0)

    def _observe_and_attach(self) -> np.ndarray:
        cfg = self.config
        watson = cfg.fitness == "watson"  # only the minimal-sensor fitness counts block finds
        obs, gap, front = self.sensors.read(
            self.scene(), contacts=(cfg.touch_distance, cfg.touch_distance if watson else -1.0))
        if watson:
            self.touched |= (gap <= cfg.touch_distance) & (self.block_state[:, None, :] == FREE)
        if cfg.attach:
            self._attach(front)
            self.pushers = self.block_attached
        return obs

    # --------------------------------------------------------------- attaching
    def _attach(self, front: np.ndarray) -> None:
        cfg = self.config
        # few fronts touch a block at any time: filter that sparse list, not [B, R, K] arrays
        bs, rs, ks = np.nonzero(front >= 0)
        side = self.block_side[bs, ks]
        keep = ((self.robot_block[bs, rs] < 0) & (self.backoff_left[bs, rs] == 0)
                & (self.block_state[bs, ks] == FREE)
                & (self.block_attached[bs, ks] < self.block_need[bs, ks])
                & ((side < 0) | (side == front[bs, rs, ks])))
        for b, r, k in zip(bs[keep], rs[keep], ks[keep], strict=True):
            if (self.robot_block[b, r] >= 0 or self.block_attached[b, k] >= self.block_need[b, k]
                    or self.block_side[b, k] not in (-1, front[b, r, k])):
                continue
            world = self.io.worlds[b]
            heading = np.array([np.cos(self.robot_angle[b, r]), np.sin(self.robot_angle[b, r])])
            tip = self.robot_xy[b, r] + cfg.robot_radius * heading
            self.joints[b][r] = world.pin(world.robots[r], world.blocks[k], tuple(tip))
            self.robot_block[b, r] = k
            self.block_attached[b, k] += 1
            self.block_side[b, k] = front[b, r, k]
            self.attach_timer[b, r] = 0.0
        attached = self.robot_block >= 0
        if not attached.any():
            return
        blk = np.where(attached, self.robot_block, 0)
        full = np.take_along_axis(self.block_attached >= self.block_need, blk, axis=1)
        waiting = attached & ~full
        self.attach_timer = np.where(waiting, self.attach_timer + cfg.dt, 0.0)
        for b, r in zip(*np.nonzero(self.attach_timer > cfg.attach_timeout + 1e-9), strict=True):
            self._detach(b, r)
            self.backoff_left[b, r] = self._backoff_steps

    def _detach(self, b: int, r: int) -> None:
        k = self.robot_block[b, r]
        joint = self.joints[b].pop(r, None)
        if joint is not None:
            self.io.worlds[b].unpin(joint)
        self.robot_block[b, r] = -1
        self.attach_timer[b, r] = 0.0
        self.block_attached[b, k] -= 1
        if self.block_attached[b, k] == 0:
            self.block_side[b, k] = -1

    def _pushing(self, vel: np.ndarray) -> np.ndarray:
        """Robots touching each block and driving into it, from pymunk's arbiters."""
        fields = pb.ArbiterFields.BODY_A_ID | pb.ArbiterFields.BODY_B_ID | pb.ArbiterFields.NORMAL
        normal_at = pb.get_arbiter_layout(fields)[pb.ArbiterFields.NORMAL][0]
        stride = pb.get_arbiter_layout(fields).float_stride
        counts = np.zeros((self.n_worlds, self.n_blocks), dtype=np.int32)
        buf = pb.Buffer()
        r_n = self.n_robots
        for b, world in enumerate(self.io.worlds):
            buf.clear()
            pb.get_space_arbiters(world.space, fields, buf)
            ids = np.frombuffer(buf.int_buf(), dtype=np.uintp).reshape(-1, 2)
            if not len(ids):
                continue
            normal = np.frombuffer(buf.float_buf()).reshape(-1, stride)[:, normal_at:normal_at + 2]
            sorted_ids, order = self._ids[b]
            pos = np.clip(np.searchsorted(sorted_ids, ids), 0, len(sorted_ids) - 1)
            known = sorted_ids[pos] == ids
            canon = np.where(known, order[pos], -1)
            a_robot = known[:, 0] & (canon[:, 0] < r_n) & known[:, 1] & (canon[:, 1] >= r_n)
            b_robot = known[:, 1] & (canon[:, 1] < r_n) & known[:, 0] & (canon[:, 0] >= r_n)
            sel = a_robot | b_robot
            if not sel.any():
                continue
            robot = np.where(a_robot, canon[:, 0], canon[:, 1])[sel]
            block = np.where(a_robot, canon[:, 1], canon[:, 0])[sel] - r_n
            n_rb = np.where(a_robot[sel, None], normal[sel], -normal[sel])
            into = np.einsum("ij,ij->i", vel[b, robot], n_rb) > 0
            np.add.at(counts[b], block[into], 1)
        return counts

    # --------------------------------------------------------------- connecting
    def _connect(self) -> None:
        ready = (self.block_state == FREE) & (self.pushers >= self.block_need)
        if not ready.any():
            return
        cfg = self.config
        reach = cfg.block_size * np.sqrt(2.0) + cfg.connect_distance
        # Every pushed block's gaps to the blocks in reach, measured at once: a refused join
        # changes nothing, and only a join (rare) snaps blocks into place, after which the
        # later candidates of its world are measured anew.
        bs, js = np.nonzero(ready)
        diff = self.block_xy[bs] - self.block_xy[bs, js][:, None]
        dist = np.hypot(diff[..., 0], diff[..., 1])
        near = dist <= reach
        near[np.arange(len(js)), js] = False
        order = np.argsort(dist, axis=1)
        rows, pos = np.nonzero(np.take_along_axis(near, order, axis=1))
        if not len(rows):
            return
        ts = order[rows, pos]
        gaps = square_gaps(self.block_xy[bs[rows], js[rows]], self.block_angle[bs[rows], js[rows]],
                           self.block_xy[bs[rows], ts], self.block_angle[bs[rows], ts],
                           cfg.block_size)
        close = gaps <= cfg.connect_distance
        rows, ts = rows[close], ts[close]  # each row's candidates, nearest first
        if not len(rows):
            return
        moved: set[int] = set()
        for b in np.unique(bs[rows]):
            for row in np.nonzero(bs == b)[0]:  # this world's pushed blocks, in index order
                j = js[row]
                if b not in moved:
                    candidates = ts[rows == row]
                elif self.block_state[b, j] == FREE:
                    candidates = self._candidates(b, j, reach)
                else:
                    continue
                if any(self._join(b, j, t) for t in candidates):
                    moved.add(int(b))

    def _candidates(self, b: int, j: int, reach: float) -> np.ndarray:
        """Blocks free block ``j`` is close enough to join, nearest first, measured now."""
        cfg = self.config
        d = np.hypot(*(self.block_xy[b] - self.block_xy[b, j]).T)
        order = np.argsort(d)
        order = order[(order != j) & (d[order] <= reach)]
        gaps = square_gaps(self.block_xy[b, j], self.block_angle[b, j],
                           self.block_xy[b, order], self.block_angle[b, order], cfg.block_size)
        return order[gaps <= cfg.connect_distance]

    def _accepts(self, b: int, tj: int, new_xy: np.ndarray, new_angle: float, z: int) -> bool:
        """Whether the schema lets a block of type ``tj`` placed at ``new_xy`` touch block ``z``."""
        tz = self.block_type[b, z]
        side_j = side_of(*(self.block_xy[b, z] - new_xy), new_angle)
        side_z = side_of(*(new_xy - self.block_xy[b, z]), self.block_angle[b, z])
        return bool(self.accepts[tj, side_j, tz] and self.accepts[tz, side_z, tj])

    def _join(self, b: int, j: int, t: int) -> bool:
        """Try to connect free block ``j`` to block ``t``; True if the connection was made."""
        cfg = self.config
        size = cfg.block_size
        xt, at = self.block_xy[b, t], self.block_angle[b, t]
        side_t = side_of(*(self.block_xy[b, j] - xt), at)
        c, s = np.cos(at), np.sin(at)
        nx, ny = LOCAL_NORMALS[side_t]
        new_xy = xt + size * np.array([c * nx - s * ny, s * nx + c * ny])
        quarter = np.pi / 2
        new_angle = at + quarter * np.round((self.block_angle[b, j] - at) / quarter)
        tj = self.block_type[b, j]
        if not self._accepts(b, tj, new_xy, new_angle, t):
            return False  # the usual refusal, retried every step a team pushes: decide it first
        # the place must be free: when the schema refuses a zone block, the next candidate's
        # side may be that very zone block's place, or a free block may lie across it
        others = self.block_state[b] != 0
        others[j] = False
        depth = overlap_depth(new_xy, new_angle, self.block_xy[b, others],
                              self.block_angle[b, others], size)
        if (depth > _FLUSH * size).any():
            return False
        neighbours = [t] + [
            z for z in np.nonzero(self.block_state[b] == ZONE)[0]
            if z != t and shares_side(new_xy, new_angle, self.block_xy[b, z], size)
            and square_gap(new_xy, new_angle, self.block_xy[b, z], self.block_angle[b, z],
                           size) <= cfg.connect_distance
        ]
        if not all(self._accepts(b, tj, new_xy, new_angle, z) for z in neighbours[1:]):
            return False
        zones = sorted({int(self.block_zone[b, z]) for z in neighbours if self.block_zone[b, z] >= 0})
        live = set(self.block_zone[b][self.block_zone[b] >= 0].tolist())
        if zones:
            zone = zones[0]
            for other in zones[1:]:
                self.block_zone[b][self.block_zone[b] == other] = zone
            self._zone_count[b] -= len(zones) - 1
        else:
            if len(live) >= cfg.max_zones:
                return False
            zone = min(set(range(cfg.max_zones)) - live)
            self._zone_count[b] += 1
        world = self.io.worlds[b]
        for k, xy, angle in ((j, new_xy, new_angle), (t, xt, at)):
            if self.block_state[b, k] != FREE:
                continue
            # the Watson fitness's b: a block counts if it connected while pushed by its quota
            # (the joiner always is; a free target only if its own robots push it too)
            self.joined_full[b, k] = self.pushers[b, k] >= self.block_need[b, k]
            for r in np.nonzero(self.robot_block[b] == k)[0]:
                self._detach(b, r)
            world.freeze_block(k, (float(xy[0]), float(xy[1])), float(angle))
            self.block_state[b, k] = ZONE
            self._in_zone[b, self.block_type[b, k]] += 1
            self.block_zone[b, k] = zone
        self.io.reindex([b])
        self.io.read_world(b)
        self.block_xy[b, j], self.block_angle[b, j] = new_xy, new_angle
        return True

    # -------------------------------------------------------------- read-outs
    def scene(self) -> Scene:
        """The arrays the sensors and the renderer read."""
        cfg = self.config
        return Scene(self.robot_xy, self.robot_angle, self.robot_active, cfg.robot_radius,
                     self.block_xy, self.block_angle, self.block_state, self.block_type,
                     self.block_need, cfg.block_size, cfg.width, cfg.height, cfg.wall_radius)

    def observe(self) -> np.ndarray:
        """Observations ``[B, R, I]`` of the current state."""
        return self.sensors.read(self.scene())

    def counts(self) -> np.ndarray:
        """Blocks of each type in construction zones ``[B, 3]`` (n_A, n_B, n_C)."""
        return self._in_zone.copy()

    def fitness(self) -> np.ndarray:
        """Team fitness of each world ``[B]`` (the construction or Watson formula, docs/construction.md)."""
        if self.config.fitness == "watson":
            found = np.minimum(self.touched.sum(axis=1), self.block_need).sum(axis=1)
            connected = self.joined_full.sum(axis=1)
            return (found + connected) / (self.n_blocks + self.block_need.sum(axis=1))
        return self.counts() @ self.weights / (self._totals @ self.weights)

    def n_zones(self) -> np.ndarray:
        """Live construction zones of each world ``[B]``."""
        return self._zone_count.copy()

    def infos(self) -> dict[str, np.ndarray]:
        """Per-world read-outs: fitness, n_A, n_B, n_C, zones and the step count."""
        n = self.counts()
        zones = self.n_zones()
        return {"fitness": self._fitness.copy(), "n_A": n[:, 0], "n_B": n[:, 1],
                "n_C": n[:, 2], "zones": zones, "step": np.full(self.n_worlds, self.t)}
