"""Bulk state of many worlds in and out through ``pymunk.batch``, zero-copy into numpy arrays."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pymunk.batch as pb

try:  # pymunk's own cffi handles: lets a batch call skip per-call set-up (see _Caller)
    from pymunk._chipmunk_cffi import ffi as _ffi
    from pymunk._chipmunk_cffi import lib as _lib
except ImportError:  # pragma: no cover - other pymunk builds fall back to the public API
    _ffi = _lib = None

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


class _Caller:
    """One world's ``get_space_bodies`` / ``set_space_bodies`` with the call data made once.

    ``pymunk.batch`` builds a ``pmBatchedData`` struct and looks the iterator up on every
    call; at hundreds of worlds a step that set-up costs as much as the copying itself.
    """

    def __init__(self, space, fields: pb.BodyFields, buf: pb.Buffer, setter: bool) -> None:
        self.space, self.fields, self.buf, self.setter = space, fields, buf, setter
        if _lib is not None:
            name = "pmSpaceBodySetIteratorFuncBatched" if setter else \
                "pmSpaceBodyGetIteratorFuncBatched"
            self._fn = _ffi.addressof(_lib, name)
            self._data = _ffi.new("pmBatchedData *")
            self._data.fields = fields.value
            self._data.floatArray = buf._float_arr
            self._data.intArray = buf._int_arr
            self._space = space._space
            self._arr = buf._float_arr
            self._n = buf._float_arr.num

    def __call__(self) -> None:
        if _lib is None:
            if self.setter:
                pb.set_space_bodies(self.space, self.fields, self.buf)
            else:
                self.buf.clear()
                pb.get_space_bodies(self.space, self.fields, self.buf)
            return
        self._arr.num = 0
        _lib.cpSpaceEachBody(self._space, self._fn, self._data)
        if self.setter:
            self._arr.num = self._n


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
        space = [w.space for w in self.worlds]
        self._getters = [_Caller(sp, _GET, gb, False) for sp, gb in zip(space, self._get_bufs, strict=True)]
        self._setters = [_Caller(sp, _SET, sb, True) for sp, sb in zip(space, self._set_bufs, strict=True)]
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
        for get in self._getters:
            get()

    def read_world(self, i: int) -> None:
        """Pull one world's bodies into its row of :attr:`raw`."""
        self._getters[i]()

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
        if _SAVEL == 2 and _AVEL == _VEL.stop:  # velocities are adjacent in both layouts
            self._set[:] = self.raw[:, :, _VEL.start:_AVEL + 1]
        else:  # pragma: no cover - another pymunk's packing order
            self._set[:, :, _SVEL] = self.raw[:, :, _VEL]
            self._set[:, :, _SAVEL] = self.raw[:, :, _AVEL]
        rows = self.rows[:, self.n_robots:2 * self.n_robots]
        self._set[self._bi, rows, _SVEL] = velocity
        self._set[self._bi, rows, _SAVEL] = angular_velocity
        for put in self._setters:
            put()

    def step(self, dt: float, substeps: int = 1) -> None:
        """Step every world."""
        for w in self.worlds:
            w.step(dt, substeps)
