"""The s-bot action split into its parts (tracks, gripper, LEDs, symbols) in one compiled pass."""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

__all__ = ["Actions", "split_actions"]


class Actions(NamedTuple):
    """One step's actions ``[B, R, A]``, taken apart (``AssemblyCore``'s meaning of each entry)."""

    raw: np.ndarray
    """The actions as float64, the ignored robots' replaced by the idle action ``[B, R, A]``."""
    wheels: np.ndarray
    """Left and right track in [−1, 1] ``[B, R, 2]``."""
    grip: np.ndarray
    """Whether the gripper is to be closed ``[B, R]``."""
    leds: np.ndarray
    """Colour code of each LED sector, 0..3 ``int8[B, R, 8]``."""
    to_child: np.ndarray
    """Symbol to the newest robot gripping me, −1 for none ``int64[B, R]``."""
    to_parent: np.ndarray
    """Symbol to the robot I grip, −1 for none ``int64[B, R]``."""


def split_actions(actions: np.ndarray, idle: np.ndarray | None, idle_action: np.ndarray) -> Actions:
    """Take ``actions [B, R, A]`` apart, the robots ``idle[B, R]`` names (None: none) doing
    ``idle_action``; a ValueError names the first entry that is not finite. The same
    values as ``np.clip`` and ``np.rint`` of each part, in one pass instead of a dozen."""
    act = np.asarray(actions, dtype=np.float64)
    raw = np.empty(act.shape)
    b, r, _ = act.shape
    wheels, grip = np.empty((b, r, 2)), np.empty((b, r), dtype=np.bool_)
    leds = np.empty((b, r, 8), dtype=np.int8)
    to_child, to_parent = np.empty((b, r), dtype=np.int64), np.empty((b, r), dtype=np.int64)
    none = idle is None
    bad = _split(act, np.zeros((1, 1), dtype=np.bool_) if none else np.asarray(idle, dtype=np.bool_),
                 none, np.asarray(idle_action, dtype=np.float64), raw, wheels, grip, leds, to_child,
                 to_parent)
    if bad >= 0:
        w, i, c = np.unravel_index(bad, act.shape)
        raise ValueError(f"action {c} of world {w} robot {i} is {raw[w, i, c]}: actions must be finite")
    return Actions(raw, wheels, grip, leds, to_child, to_parent)


@numba.njit(cache=True, inline="always")
def _rint_clip(x: float, lo: float, hi: float) -> int:
    return int(min(max(np.rint(x), lo), hi))


@numba.njit(cache=True)
def _split(act, idle, none, idle_action, raw, wheels, grip, leds, to_child, to_parent) -> int:
    """Fill the parts; the flat index of the first entry that is not finite, else −1."""
    n_worlds, n, size = act.shape
    bad = -1
    for w in range(n_worlds):
        for i in range(n):
            row = act[w, i] if none or not idle[w, i] else idle_action
            for c in range(size):
                raw[w, i, c] = row[c]
                if bad < 0 and not np.isfinite(row[c]):
                    bad = (w * n + i) * size + c
            if bad >= 0:
                continue
            wheels[w, i, 0] = min(max(row[0], -1.0), 1.0)
            wheels[w, i, 1] = min(max(row[1], -1.0), 1.0)
            grip[w, i] = row[2] > 0.5
            for s in range(8):
                leds[w, i, s] = _rint_clip(row[3 + s], 0.0, 3.0)
            to_child[w, i] = _rint_clip(row[11], -1.0, 31.0)
            to_parent[w, i] = _rint_clip(row[12], -1.0, 31.0)
    return bad
