"""Differential drive: wheel outputs in [0, 1] to the velocity and spin of each robot's control body."""

from __future__ import annotations

import numpy as np

from swarmenv.sim.world import RobotSpec

__all__ = ["wheel_velocities"]


def wheel_velocities(outputs: np.ndarray, angle: np.ndarray,
                     spec: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
    """Map outputs ``[..., 2]`` (left, right in [0, 1]) and headings to world velocity and spin.

    Drive per wheel is ``d = 2·o − 1``; full drive on both wheels is ``spec.max_speed``.
    """
    d = 2.0 * outputs - 1.0
    v_left = d[..., 0] * spec.max_speed
    v_right = d[..., 1] * spec.max_speed
    speed = 0.5 * (v_left + v_right)
    omega = (v_right - v_left) / spec.wheel_base
    vel = np.stack((speed * np.cos(angle), speed * np.sin(angle)), axis=-1)
    return vel, omega
