"""The straightforward HyperNEAT path, one link and one robot at a time (PUREPLES style).

Used as the reference the batched path is tested against and as the baseline of
``python -m evolve bench``; never in evolution.
"""

from __future__ import annotations

import math

import neat
import numpy as np

from hyperneat.substrate import Substrate

__all__ = ["ReferenceNetwork", "reference_network"]


def _expressed(w: float, threshold: float, max_weight: float) -> float:
    if abs(w) <= threshold:
        return 0.0
    return math.copysign((abs(w) - threshold) / (1.0 - threshold) * max_weight, w)


def _steepened(z: float) -> float:
    z = max(-60.0, min(60.0, 4.9 * z))
    return 1.0 / (1.0 + math.exp(-z))


class ReferenceNetwork:
    """A substrate as a ``neat.nn.FeedForwardNetwork`` built from per-link CPPN queries."""

    def __init__(self, net: neat.nn.FeedForwardNetwork, flags: np.ndarray | None) -> None:
        self.net = net
        self.flags = None if flags is None else [float(f) for f in flags]

    def activate(self, obs: list[float]) -> list[float]:
        """Left and right wheel for one robot's observation."""
        if self.flags is not None:
            obs = [o * f for o, f in zip(obs, self.flags, strict=True)]
        return self.net.activate(list(obs))


def reference_network(genome: neat.DefaultGenome, config: neat.Config, substrate: Substrate,
                      flags: np.ndarray | None = None) -> ReferenceNetwork:
    """Query the CPPN once per link (``activate`` each time) and wire the substrate network."""
    cppn = neat.nn.FeedForwardNetwork.create(genome, config)
    th, mw = substrate.threshold, substrate.max_weight

    def query(a, b) -> tuple[float, float]:
        dx, dy, dz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
        out = cppn.activate([a[0], a[1], a[2], b[0], b[1], b[2],
                             math.sqrt(dx * dx + dy * dy + dz * dz), math.atan2(dy, dx)])
        return out[0], out[1]

    n = substrate.n_inputs
    inputs = [-(i + 1) for i in range(n)]
    hidden = [2 + j for j in range(n)]
    outputs = [0, 1]
    origin = (0.0, 0.0, 0.0)
    agg = sum
    node_evals = []
    for j, h in enumerate(hidden):
        links = [(inputs[i], _expressed(query(substrate.inputs[i], substrate.hidden[j])[0], th, mw))
                 for i in range(n)]
        bias = _expressed(query(origin, substrate.hidden[j])[1], th, mw)
        node_evals.append((h, _steepened, agg, bias, 1.0, [lk for lk in links if lk[1] != 0.0]))
    for k, o in enumerate(outputs):
        links = [(hidden[j], _expressed(query(substrate.hidden[j], substrate.outputs[k])[0], th, mw))
                 for j in range(n)]
        bias = _expressed(query(origin, substrate.outputs[k])[1], th, mw)
        node_evals.append((o, _steepened, agg, bias, 1.0, [lk for lk in links if lk[1] != 0.0]))
    return ReferenceNetwork(neat.nn.FeedForwardNetwork(inputs, outputs, node_evals), flags)
