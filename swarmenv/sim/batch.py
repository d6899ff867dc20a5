"""Bulk state of many worlds in and out through ``pymunk.batch``, zero-copy into numpy arrays."""

from __future__ import annotations

import gc
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from functools import cache
from itertools import pairwise

import numpy as np
import pymunk
import pymunk.batch as pb

from swarmenv.sim.world import World

try:  # pymunk's own cffi handles: lets a batch call skip per-call set-up (see _Caller)
    from pymunk._chipmunk_cffi import ffi as _ffi
    from pymunk._chipmunk_cffi import lib as _lib
except ImportError:  # pragma: no cover - other pymunk builds fall back to the public API
    _ffi = _lib = None

__all__ = ["COLLECT_FROM", "WorldBatch", "building", "check_threads"]


def check_threads(threads: int) -> int:
    """``threads`` as an int, or a ValueError saying what is valid."""
    if not isinstance(threads, (int, np.integer)) or isinstance(threads, bool) or threads < 1:
        raise ValueError(f"threads must be a positive integer, got {threads!r}")
    return int(threads)


COLLECT_FROM = 64
"""Dropped worlds from which a reset frees them with a full garbage collection of its own."""


@contextmanager
def building(dropped: int) -> Iterator[None]:
    """Around the building of a batch's new worlds, after the old ones' references are dropped.

    pymunk objects sit in reference cycles (their C handles), so dropped worlds wait for the
    cyclic collector. A full collection costs about the whole heap (0.1-0.3 s with torch
    loaded): worth it for ``dropped >= COLLECT_FROM`` worlds, whose garbage would trigger
    one soon anyway, but not for a one-world episode, whose ~1000 objects Python's own
    collector frees with other garbage later. Collection passes are kept out of the
    building itself, which they would slow down threefold. The worlds built do not depend
    on when the old ones are freed.
    """
    was_on = gc.isenabled()
    if dropped >= COLLECT_FROM:
        gc.collect()
    gc.disable()
    try:
        yield
    finally:
        if was_on:
            gc.enable()


@cache
def _pool(threads: int) -> ThreadPoolExecutor:
    """One thread pool per size for the process: batches are rebuilt every reset, pools are not."""
    return ThreadPoolExecutor(threads, thread_name_prefix="swarmenv-step")

# the pymunk.Space bookkeeping that WorldBatch.step checks before stepping a space in C alone
_FAST_STEP = all(hasattr(pymunk.Space(), a) for a in (
    "_bodies_to_check", "_add_later", "_remove_later", "_post_step_callbacks", "_handlers",
    "_removed_shapes", "threaded", "_space"))

_GET = pb.BodyFields.POSITION | pb.BodyFields.ANGLE | pb.BodyFields.VELOCITY | \
    pb.BodyFields.ANGULAR_VELOCITY
_SET = pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY
_GET_LAYOUT = pb.get_body_layout(_GET)
_SET_LAYOUT = pb.get_body_layout(_SET)


def _cols(layout: pb.Layout, field: pb.BodyFields) -> slice:
    off, size = layout[field]
    return slice(off, off + size)


_POSE = pb.BodyFields.ANGLE | pb.BodyFields.POSITION
_POSE_LAYOUT = pb.get_body_layout(_POSE)
_ANG, _POS = _GET_LAYOUT[pb.BodyFields.ANGLE][0], _cols(_GET_LAYOUT, pb.BodyFields.POSITION)
_PANG, _PPOS = _POSE_LAYOUT[pb.BodyFields.ANGLE][0], _cols(_POSE_LAYOUT, pb.BodyFields.POSITION)
_SVEL, _SAVEL = _cols(_SET_LAYOUT, pb.BodyFields.VELOCITY), _SET_LAYOUT[pb.BodyFields.ANGULAR_VELOCITY][0]


def _body_ids(space: pymunk.Space) -> np.ndarray:
    buf = pb.Buffer()
    pb.get_space_bodies(space, pb.BodyFields.BODY_ID, buf)
    return np.frombuffer(buf.int_buf(), dtype=np.uintp).copy()


class _Caller:
    """One ``get_space_bodies`` / ``set_space_bodies`` call with its call data made once.

    ``pymunk.batch`` builds a ``pmBatchedData`` struct and looks the iterator up on every
    call; at hundreds of worlds a step that set-up costs as much as the copying itself.
    """

    def __init__(self, space: pymunk.Space, fields: pb.BodyFields, buf: pb.Buffer,
                 setter: bool) -> None:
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
            if not self.setter:
                self.buf.clear()
            (pb.set_space_bodies if self.setter else pb.get_space_bodies)(
                self.space, self.fields, self.buf)
            return
        self._arr.num = 0
        _lib.cpSpaceEachBody(self._space, self._fn, self._data)
        if self.setter:
            self._arr.num = self._n


class WorldBatch:
    """``B`` worlds of identical shape (same robots and blocks) read and driven as arrays.

    Each world's bodies are read with one C call into a row of a preallocated numpy array
    (a ``pymunk.batch.Buffer`` bound to it, no copies). All robots' control bodies sit in
    one shared, never-stepped space, so one C call sets every drive of every world.
    Bodies are iterated in pymunk's native order, which changes when a body changes type;
    :meth:`reindex` re-reads it for the worlds where that happened.
    """

    def __init__(self, worlds: Sequence[World], threads: int = 1) -> None:
        self.threads = check_threads(threads)
        self.worlds = list(worlds)
        first = self.worlds[0]
        self.n_robots = len(first.robots)
        self.n_blocks = len(first.blocks)
        self.control_space = first.control_space
        for w in self.worlds:
            if len(w.robots) != self.n_robots or len(w.blocks) != self.n_blocks:
                raise ValueError("all worlds of a batch need the same robots and blocks")
            if w.control_space is not self.control_space:
                raise ValueError("all worlds of a batch must share one control space")
        b = len(self.worlds)
        self.n_bodies = len(first.space.bodies) + 1  # the space's own static body is iterated
        stride = _GET_LAYOUT.float_stride
        # One spare element a row: pymunk reallocates a bound buffer that is exactly full.
        self._get_mem = np.zeros((b, self.n_bodies * stride + 1))
        self.raw = self._get_mem[:, :-1].reshape(b, self.n_bodies, stride)
        """Last read state of every body ``[B, n_bodies, 6]``, in native order."""
        self._getters = []
        for w, mem in zip(self.worlds, self._get_mem, strict=True):
            buf = pb.Buffer()
            buf.set_float_buf(mem)
            self._getters.append(_Caller(w.space, _GET, buf, False))
        if _lib is not None:
            self._get_args = [(g._space, g._fn, g._data, g._arr) for g in self._getters]
        n_ctrl = len(self.control_space.bodies)
        self._ctrl_mem = np.zeros(n_ctrl * _SET_LAYOUT.float_stride + 1)
        self._ctrl = self._ctrl_mem[:-1].reshape(n_ctrl, _SET_LAYOUT.float_stride)
        ctrl_buf = pb.Buffer()
        ctrl_buf.set_float_buf(self._ctrl_mem)
        self._setter = _Caller(self.control_space, _SET, ctrl_buf, True)
        where = {int(v): k for k, v in enumerate(_body_ids(self.control_space))}
        self.ctrl_rows = np.array([[where[c.id] for c in w.controls] for w in self.worlds],
                                  dtype=np.intp).reshape(b, self.n_robots)
        flat = self.ctrl_rows.ravel()
        # the control rows in order, as pymunk keeps them for one world built alone: a slice
        # then writes them (a fancy index copies through a gather, several times slower)
        self._ctrl_slice = (slice(int(flat[0]), int(flat[0]) + flat.size)
                            if flat.size and (np.diff(flat) == 1).all() else None)
        # rows[b, j]: native row of canonical body j (robots, then blocks) in world b.
        self.rows = np.zeros((b, self.n_robots + self.n_blocks), dtype=np.intp)
        self.reindex(range(b))
        self._bi = np.arange(b)[:, None]

    def reindex(self, which: Sequence[int] | range) -> None:
        """Re-read the native body order of the given worlds."""
        for i in which:
            w = self.worlds[i]
            where = {int(v): k for k, v in enumerate(_body_ids(w.space))}
            self.rows[i] = [where[body.id] for body in w.robots + w.blocks]

    def place(self, robot_xy: np.ndarray, robot_angle: np.ndarray, block_xy: np.ndarray,
              block_angle: np.ndarray) -> None:
        """Set every robot's and block's pose (one C call a world), then re-read the state."""
        self.read()
        # every body's pose in native order (the static ones keep theirs), then the new ones
        pose = np.empty((*self.raw.shape[:2], _POSE_LAYOUT.float_stride))
        pose[..., _PANG] = self.raw[..., _ANG]
        pose[..., _PPOS] = self.raw[..., _POS]
        r = self.n_robots
        pose[self._bi, self.rows[:, :r], _PANG] = robot_angle
        pose[self._bi, self.rows[:, :r], _PPOS] = robot_xy
        pose[self._bi, self.rows[:, r:], _PANG] = block_angle
        pose[self._bi, self.rows[:, r:], _PPOS] = block_xy
        for w, rec in zip(self.worlds, pose, strict=True):
            buf = pb.Buffer()
            mem = np.concatenate([rec.ravel(), [0.0]])
            buf.set_float_buf(mem)
            pb.set_space_bodies(w.space, _POSE, buf)
            w.space.reindex_static()
        self.read()

    def read(self) -> None:
        """Pull every world's bodies into :attr:`raw` (one C call a world)."""
        if _lib is None:  # pragma: no cover
            for get in self._getters:
                get()
            return
        each = _lib.cpSpaceEachBody  # the per-world call, inlined: this loop is hot
        for space, fn, data, arr in self._get_args:
            arr.num = 0
            each(space, fn, data)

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
        return self._gather(self.n_robots, self.n_robots + self.n_blocks)

    fields = {"pos": _POS,
              "angle": _ANG,
              "vel": _cols(_GET_LAYOUT, pb.BodyFields.VELOCITY),
              "angvel": _GET_LAYOUT[pb.BodyFields.ANGULAR_VELOCITY][0]}
    """Column of each quantity in a record returned by :meth:`robots` and :meth:`blocks`."""

    def drive(self, velocity: np.ndarray, angular_velocity: np.ndarray) -> None:
        """Set every robot's control-body velocity ``[B, R, 2]`` and spin ``[B, R]`` (one C call)."""
        if self._ctrl_slice is not None:
            rows = self._ctrl[self._ctrl_slice]
            rows[:, _SVEL] = np.reshape(velocity, (-1, 2))
            rows[:, _SAVEL] = np.reshape(angular_velocity, -1)
        else:
            self._ctrl[self.ctrl_rows, _SVEL] = velocity
            self._ctrl[self.ctrl_rows, _SAVEL] = angular_velocity
        self._setter()

    def step(self, dt: float, substeps: int = 1, read: bool = False) -> None:
        """Step every world; with ``read``, also pull its bodies into :attr:`raw`.

        Reading a world right after its step finds its bodies still in cache, which a second
        pass over hundreds of worlds would not. A space with nothing for pymunk's Python
        ``Space.step`` to do around the C step (no bodies to check, nothing added or removed
        while locked, no post-step callbacks or collision handlers) is stepped by the C call
        alone: the same ``cpSpaceStep``, without the wrapper's per-call cost.

        With ``threads > 1`` the worlds are stepped in that many contiguous groups on a
        thread pool: ``cpSpaceStep`` runs without the GIL, and the worlds share nothing
        but the never-stepped control space, so the result is the same as stepping in turn.
        """
        n = len(self.worlds)
        if self.threads == 1 or n < 2:
            self._step_range(0, n, dt, substeps, read)
            return
        bounds = np.linspace(0, n, min(self.threads, n) + 1).astype(int)
        jobs = [_pool(self.threads).submit(self._step_range, int(lo), int(hi), dt, substeps, read)
                for lo, hi in pairwise(bounds)]
        for job in jobs:
            job.result()  # re-raises a group's error here

    def _step_range(self, lo: int, hi: int, dt: float, substeps: int, read: bool) -> None:
        if _lib is None or not _FAST_STEP:  # pragma: no cover - other pymunk builds
            for i in range(lo, hi):
                self.worlds[i].step(dt, substeps)
                if read:
                    self.read_world(i)
            return
        h = dt / substeps  # as World.step divides it
        step = _lib.cpSpaceStep
        each = _lib.cpSpaceEachBody
        for i in range(lo, hi):
            w = self.worlds[i]
            space, fn, data, arr = self._get_args[i]
            py = w.space
            if (py._bodies_to_check or py._add_later or py._remove_later
                    or py._post_step_callbacks or py._handlers or py.threaded):
                w.step(dt, substeps)
            else:
                for _ in range(substeps):
                    step(space, h)
                if py._removed_shapes:
                    py._removed_shapes.clear()
            if read:
                arr.num = 0
                each(space, fn, data)
