"""Construction schemas: which block types may join which side of which block."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

__all__ = ["LEVEL3_SCHEMA", "SIDES", "TYPES", "Schema", "side_of", "side_table"]

TYPES = ("A", "B", "C")
SIDES = ("left", "right", "up", "down")
"""Sides in the block's own frame: left = −x, right = +x, up = +y, down = −y."""

Schema = Mapping[str, Mapping[str, tuple[str, ...]]]
"""``schema[block_type][side]`` lists the types that may join that side."""

LEVEL3_SCHEMA: Schema = {
    "A": {"left": ("A", "B"), "right": ("A", "B"), "up": ("A", "C"), "down": ("A", "C")},
    "B": {"left": ("A",), "right": ("A",), "up": ("B", "C"), "down": ("B", "C")},
    "C": {"left": ("C",), "right": ("C",), "up": ("A", "B"), "down": ("A", "B")},
}


def side_table(schema: Schema | None) -> np.ndarray:
    """``accepts[type, side, other_type]`` as a boolean array; all True without a schema."""
    table = np.ones((len(TYPES), len(SIDES), len(TYPES)), dtype=bool)
    if schema is None:
        return table
    table[:] = False
    for t, sides in schema.items():
        if t not in TYPES:
            raise ValueError(f"schema names unknown block type {t!r}; valid: {TYPES}")
        for side, accepted in sides.items():
            if side not in SIDES:
                raise ValueError(f"schema for {t} names unknown side {side!r}; valid: {SIDES}")
            for other in accepted:
                if other == "X":
                    continue
                if other not in TYPES:
                    raise ValueError(
                        f"schema {t}.{side} accepts unknown type {other!r}; valid: {TYPES} or X"
                    )
                table[TYPES.index(t), SIDES.index(side), TYPES.index(other)] = True
    return table


def side_of(offset_x: float, offset_y: float, angle: float) -> int:
    """Which side of a block (at ``angle``) faces a point at world offset (x, y) from its centre."""
    c, s = np.cos(angle), np.sin(angle)
    lx = c * offset_x + s * offset_y
    ly = -s * offset_x + c * offset_y
    if abs(lx) >= abs(ly):
        return 1 if lx > 0 else 0
    return 2 if ly > 0 else 3
