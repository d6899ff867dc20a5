"""Bulk state of many worlds in and out through ``pymunk.batch``, zero-copy into numpy arrays."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pymunk.batch as pb

from swarmenv.sim.world import World

__all__ = ["WorldBatch"]

_GET = pb.BodyFields.POSITION | pb.BodyFields.ANGLE | pb.BodyFields.VELOCITY | \
    pb.BodyFields.ANGULAR_VELOCITY
_SET = pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY
_GET_LAYOUT = pb.get_body_layout(_GET)
_SET_LAYOUT = pb.get_body_layout(_SET)


def _cols(layout: pb.Layout, field: pb.BodyFields) -> slice:
    off, size = layout[field]
    return slice(off, off + size)


_POS, _ANG = _cols(_GET_LAYOUT, pb.BodyFields.POSITION), _GET_LAYOUT[pb.BodyFields.ANGLE][0]
_VEL = _cols(_GET_LAYOUT, pb.BodyFields.VELOCITY)
_AVEL = _GET_LAYOUT[pb.BodyFields.ANGULAR_VELOCITY][0]
_SVEL = _cols(_SET_LAYOUT, pb.BodyFields.VELOCITY)
_SAVEL = _SET_LAYOUT[pb.BodyFields.ANGULAR_VELOCITY][0]


class WorldBatch:
    """``B`` worlds of identical shape (same robots and blocks) read and driven as arrays.

    Each world gets one ``pymunk.batch.Buffer`` bound to a row of a preallocated numpy array,
    so ``get_space_bodies`` writes straight into numpy (one C call a world, no copies).
    Bodies are iterated in pymunk's native order, which changes when a body changes type;
    :meth:`reindex` re-reads it for the worlds where that happened.
    """

    def __init__(self, worlds: Sequence[World]) -> None:
        self.worlds = list(worlds)
        first = self.worlds[0]
        self.n_robots = len(first.robots)
        self.n_blocks = len(first.blocks)
        for w in self.worlds:
            if len(w.robots) != self.n_robots or len(w.blocks) != self.n_blocks:
                raise ValueError("all worlds of a batch need the same robots and blocks")
        self.n_bodies = len(first.space.bodies) + 1  # the space's own static body is iterated
        b, n = len(self.worlds), self.n_bodies
        # One spare element: pymunk reallocates a bound buffer that is exactly full.
        self._get_mem = np.zeros((b, n * _GET_LAYOUT.float_stride + 1))
        self._set_mem = np.zeros((b, n * _SET_LAYOUT.float_stride + 1))
        self.raw = self._get_mem[:, :-1].reshape(b, n, _GET_LAYOUT.float_stride)
        self._set = self._set_mem[:, :-1].reshape(b, n, _SET_LAYOUT.float_stride)
        self._get_bufs, self._set_bufs = [], []
        for i in range(b):
            gb, sb = pb.Buffer(), pb.Buffer()
            gb.set_float_buf(self._get_mem[i])
            sb.set_float_buf(self._set_mem[i])
            self._get_bufs.append(gb)
            self._set_bufs.append(sb)
        # rows[b, j]: native row of canonical body j (robots, then controls, then blocks).
        self.rows = np.zeros((b, 2 * self.n_robots + self.n_blocks), dtype=np.intp)
        self.reindex(range(b))
        self._bi = np.arange(b)[:, None]

    def reindex(self, which: Sequence[int] | range) -> None:
        """Re-read the native body order of the given worlds."""
        buf = pb.Buffer()
        for i in which:
            w = self.worlds[i]
            buf.clear()
            pb.get_space_bodies(w.space, pb.BodyFields.BODY_ID, buf)
            ids = np.frombuffer(buf.int_buf(), dtype=np.uintp)
            where = {int(v): k for k, v in enumerate(ids)}
            canon = w.robots + w.controls + w.blocks
            self.rows[i] = [where[body.id] for body in canon]

    def read(self) -> None:
        """Pull every world's bodies into :attr:`raw` (one C call a world)."""
        get = pb.get_space_bodies
        for w, buf in zip(self.worlds, self._get_bufs, strict=True):
            buf.clear()
            get(w.space, _GET, buf)

    def read_world(self, i: int) -> None:
        """Pull one world's bodies into its row of :attr:`raw`."""
        buf = self._get_bufs[i]
        buf.clear()
        pb.get_space_bodies(self.worlds[i].space, _GET, buf)

    def _gather(self, lo: int, hi: int) -> np.ndarray:
        return self.raw[self._bi, self.rows[:, lo:hi]]

    def robots(self) -> np.ndarray:
        """Robot records ``[B, R, 6]``: the layout of :attr:`fields`."""
        return self._gather(0, self.n_robots)

    def blocks(self) -> np.ndarray:
        """Block records ``[B, K, 6]``."""
        r = self.n_robots
        return self._gather(2 * r, 2 * r + self.n_blocks)

    fields = {"pos": _POS, "angle": _ANG, "vel": _VEL, "angvel": _AVEL}
    """Column of each quantity in a record returned by :meth:`robots` and :meth:`blocks`."""

    def drive(self, velocity: np.ndarray, angular_velocity: np.ndarray) -> None:
        """Set every robot's control-body velocity ``[B, R, 2]`` and spin ``[B, R]``.

        The other bodies get back the velocities read by the last :meth:`read`, so
        call this right after ``read`` and before stepping.
        """
        self._set[:, :, _SVEL] = self.raw[:, :, _VEL]
        self._set[:, :, _SAVEL] = self.raw[:, :, _AVEL]
        rows = self.rows[:, self.n_robots:2 * self.n_robots]
        self._set[self._bi, rows, _SVEL] = velocity
        self._set[self._bi, rows, _SAVEL] = angular_velocity
        put = pb.set_space_bodies
        for w, buf in zip(self.worlds, self._set_bufs, strict=True):
            put(w.space, _SET, buf)

    def step(self, dt: float, substeps: int = 1) -> None:
        """Step every world."""
        for w in self.worlds:
            w.step(dt, substeps)
