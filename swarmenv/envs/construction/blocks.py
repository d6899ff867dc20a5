"""Square-block geometry for connection tests: side normals and the gap between two squares."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["LOCAL_NORMALS", "corners", "overlap_depth", "shares_side", "square_gap", "square_gaps"]

LOCAL_NORMALS = ((-1.0, 0.0), (1.0, 0.0), (0.0, 1.0), (0.0, -1.0))
"""Outward normal of each side (left, right, up, down) in the block's own frame."""

_UNIT = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])


def corners(xy: ArrayLike, angle: float, size: float) -> np.ndarray:
    """The four corners ``[4, 2]`` of a square block, counter-clockwise."""
    return _corners(np.asarray(xy, dtype=np.float64), angle, size)


def _point_square_distance(points: np.ndarray, xy: np.ndarray, angle: ArrayLike,
                           size: float) -> np.ndarray:
    """Distance from ``points[..., P, 2]`` to squares at ``xy[..., 2]``, ``angle[...]``."""
    c, s = np.cos(angle)[..., None], np.sin(angle)[..., None]
    dx = points[..., 0] - xy[..., None, 0]
    dy = points[..., 1] - xy[..., None, 1]
    ox = np.maximum(np.abs(c * dx + s * dy) - size / 2, 0.0)
    oy = np.maximum(np.abs(-s * dx + c * dy) - size / 2, 0.0)
    return np.hypot(ox, oy)


def _corners(xy: np.ndarray, angle: ArrayLike, size: float) -> np.ndarray:
    """Corners ``[..., 4, 2]`` of squares at ``xy[..., 2]``, ``angle[...]``."""
    c, s = np.cos(angle), np.sin(angle)
    rot_t = np.stack((np.stack((c, s), axis=-1), np.stack((-s, c), axis=-1)), axis=-2)
    return xy[..., None, :] + (size * _UNIT) @ rot_t  # matmul, as a single square's corners


def square_gaps(xy_a: ArrayLike, angle_a: ArrayLike, xy_b: ArrayLike, angle_b: ArrayLike,
                size: float) -> np.ndarray:
    """Edge-to-edge distances ``[N]`` between squares a and b (0 where they overlap).

    ``xy_a`` is ``[2]`` (one square against ``N``) or ``[N, 2]`` (``N`` pairs), and so on.

    For two disjoint convex polygons the closest pair of points always includes a vertex
    of one of them, so checking each square's corners against the other is exact.
    """
    xy_b, angle_b = np.asarray(xy_b, dtype=np.float64), np.asarray(angle_b, dtype=np.float64)
    xy_a = np.broadcast_to(np.asarray(xy_a, dtype=np.float64), xy_b.shape)
    angle_a = np.broadcast_to(np.asarray(angle_a, dtype=np.float64), angle_b.shape)
    a_to_b = _point_square_distance(_corners(xy_a, angle_a, size), xy_b, angle_b, size)
    b_to_a = _point_square_distance(_corners(xy_b, angle_b, size), xy_a, angle_a, size)
    return np.minimum(a_to_b.min(axis=-1), b_to_a.min(axis=-1))


def square_gap(xy_a: ArrayLike, angle_a: float, xy_b: ArrayLike, angle_b: float,
               size: float) -> float:
    """Edge-to-edge distance between two equal squares (0 when they overlap)."""
    return float(square_gaps(xy_a, angle_a, np.asarray(xy_b)[None], [angle_b], size)[0])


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
