"""Angles wrapped into [−π, π] in compiled code: Python's float modulo, bit for bit, cheaply."""

from __future__ import annotations

import math

import numba

__all__ = ["wrap"]

_TURN = 2 * math.pi


@numba.njit(cache=True, fastmath=False, inline="always")
def wrap(a: float) -> float:
    """``(a + π) % (2π) − π``, the same bits. Within one turn of the range ``fmod`` (the slow
    part of ``%``) returns its argument, so there ``%`` is the argument itself, or it plus 2π
    when negative; only angles farther off take the full modulo."""
    x = a + math.pi
    if 0.0 <= x < _TURN:
        return x - math.pi
    if -_TURN < x < 0.0:
        return (x + _TURN) - math.pi
    return x % _TURN - math.pi
