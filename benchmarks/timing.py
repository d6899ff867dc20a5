"""Shared timing for the benchmarks: an env driven by a controller, the two timed apart."""

from __future__ import annotations

import time


def time_control_loop(env, controller, obs, steps: int) -> tuple[float, float]:
    """Mean wall seconds per step of ``env.step`` and of ``controller.act`` over ``steps``
    steps from ``obs``."""
    env_s = act_s = 0.0
    for _ in range(steps):
        t0 = time.perf_counter()
        action = controller.act(obs)
        t1 = time.perf_counter()
        obs, *_ = env.step(action)
        t2 = time.perf_counter()
        act_s += t1 - t0
        env_s += t2 - t1
    return env_s / steps, act_s / steps
