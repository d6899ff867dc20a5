"""Square-block geometry for connection tests: side normals and the gap between two squares."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["LOCAL_NORMALS", "corners", "overlap_depth", "shares_side", "square_gap"]

LOCAL_NORMALS = ((-1.0, 0.0), (1.0, 0.0), (0.0, 1.0), (0.0, -1.0))
"""Outward normal of each side (left, right, up, down) in the block's own frame."""

_UNIT = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])


def corners(xy: np.ndarray, angle: float, size: float) -> np.ndarray:
    """The four corners ``[4, 2]`` of a square block, counter-clockwise."""
    c, s = np.cos(angle), np.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    return np.asarray(xy) + (size * _UNIT) @ rot.T


def _point_square_distance(points: np.ndarray, xy: np.ndarray, angle: float,
                           size: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    d = points - xy
    local = np.stack((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]), axis=1)
    outside = np.maximum(np.abs(local) - size / 2, 0.0)
    return np.hypot(outside[:, 0], outside[:, 1])


def square_gap(xy_a: np.ndarray, angle_a: float, xy_b: np.ndarray, angle_b: float,
               size: float) -> float:
    """Edge-to-edge distance between two equal squares (0 when they overlap).

    For two disjoint convex polygons the closest pair of points always includes a vertex
    of one of them, so checking each square's corners against the other is exact.
    """
    ca = corners(xy_a, angle_a, size)
    cb = corners(xy_b, angle_b, size)
    return float(min(_point_square_distance(ca, np.asarray(xy_b), angle_b, size).min(),
                     _point_square_distance(cb, np.asarray(xy_a), angle_a, size).min()))


def shares_side(xy: np.ndarray, angle: float, other_xy: np.ndarray, size: float) -> bool:
    """Whether a block at ``other_xy`` sits beside a side of this one, not just at a corner."""
    c, s = np.cos(angle), np.sin(angle)
    dx, dy = np.asarray(other_xy) - np.asarray(xy)
    lateral = min(abs(c * dx + s * dy), abs(-s * dx + c * dy))
    return bool(lateral < size * (1 - 1e-6))


def overlap_depth(xy: ArrayLike, angle: ArrayLike, other_xy: ArrayLike, other_angle: ArrayLike,
                  size: float) -> np.ndarray:
    """How deep squares overlap (≤ 0 when apart or flush); the arguments broadcast together.

    Separating-axis test: two convex polygons overlap exactly when their projections overlap
    on every side normal of both, and the smallest such overlap is the penetration depth.
    """
    xy, other_xy = np.asarray(xy, dtype=np.float64), np.asarray(other_xy, dtype=np.float64)
    angle, other_angle = np.asarray(angle, dtype=np.float64), np.asarray(other_angle, np.float64)
    delta = other_xy - xy
    # the two side normals of each square, as angles along a last axis of 4
    axes = np.stack(np.broadcast_arrays(angle, angle + np.pi / 2, other_angle,
                                        other_angle + np.pi / 2), axis=-1)
    centre_gap = np.abs(delta[..., :1] * np.cos(axes) + delta[..., 1:] * np.sin(axes))

    def extent(phi: np.ndarray) -> np.ndarray:  # half-width of a square on each axis
        turn = phi[..., None] - axes
        return 0.5 * size * (np.abs(np.cos(turn)) + np.abs(np.sin(turn)))

    return (extent(angle) + extent(other_angle) - centre_gap).min(axis=-1)
