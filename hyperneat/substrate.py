"""The HyperNEAT substrate of a morphology: node positions, CPPN queries and decoded weights."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from swarmenv.morphologies import Morphology, get

__all__ = ["Substrate", "SubstrateWeights", "expressed"]

OUTPUT_XY = ((0.0, 0.5), (0.0, -0.5))
"""Left and right wheel: mirror images about the heading."""


def expressed(w: torch.Tensor, threshold: float = 0.2, max_weight: float = 5.0) -> torch.Tensor:
    """A CPPN output as a substrate weight: 0 unless |w| > threshold, then scaled to max_weight."""
    mag = (torch.abs(w) - threshold) / (1.0 - threshold) * max_weight
    return torch.where(torch.abs(w) > threshold, torch.sign(w) * mag, torch.zeros_like(w))


@dataclass(frozen=True)
class SubstrateWeights:
    """Weights of ``G`` substrate networks: inputs → hidden → two wheels."""

    w_ih: torch.Tensor
    """Input-to-hidden weights ``[G, I, I]`` (from, to)."""
    b_h: torch.Tensor
    """Hidden biases ``[G, I]``."""
    w_ho: torch.Tensor
    """Hidden-to-output weights ``[G, I, 2]``."""
    b_o: torch.Tensor
    """Output biases ``[G, 2]``."""

    @staticmethod
    def stack(items: list[SubstrateWeights]) -> SubstrateWeights:
        """Concatenate along the genome axis."""
        return SubstrateWeights(*(torch.cat([getattr(w, f) for w in items]) for f in
                                  ("w_ih", "b_h", "w_ho", "b_o")))


class Substrate:
    """Node layout of one morphology (docs/hyperneat.md) and the CPPN queries for its links.

    Inputs sit at z = −1 on their type's ring at their bearing, the hidden layer repeats them
    at z = 0, the wheels are at (0, ±0.5, +1). Positions depend on sensor type and bearing
    only, never on sensor indices, so one CPPN gives a controller for any morphology.
    """

    def __init__(self, morphology: int | str | Morphology, threshold: float = 0.2,
                 max_weight: float = 5.0) -> None:
        self.morphology = get(morphology)
        self.threshold = threshold
        self.max_weight = max_weight
        xy = np.array(self.morphology.substrate_positions(), dtype=np.float64)
        n = len(xy)
        self.n_inputs = n
        self.inputs = np.column_stack([xy, np.full(n, -1.0)])
        self.hidden = np.column_stack([xy, np.zeros(n)])
        self.outputs = np.array([[x, y, 1.0] for x, y in OUTPUT_XY])
        origin = np.zeros((1, 3))
        src = np.concatenate([np.repeat(self.inputs, n, axis=0),        # input i -> hidden j
                              np.repeat(self.hidden, 2, axis=0),        # hidden j -> wheel k
                              np.repeat(origin, n + 2, axis=0)])        # biases of hidden, wheels
        dst = np.concatenate([np.tile(self.hidden, (n, 1)), np.tile(self.outputs, (n, 1)),
                              self.hidden, self.outputs])
        d = dst - src
        delta = np.linalg.norm(d, axis=1)
        angle = np.arctan2(d[:, 1], d[:, 0])
        self.queries = torch.tensor(np.column_stack([src, dst, delta, angle]), dtype=torch.float64)
        """CPPN inputs ``[N, 8]`` (x1, y1, z1, x2, y2, z2, delta, angle) for every link and bias."""
        self._sizes = (n * n, n * 2, n, 2)

    def decode(self, out: torch.Tensor) -> SubstrateWeights:
        """Weights of one network from the CPPN outputs ``[N, 2]`` on :attr:`queries`."""
        n = self.n_inputs
        a, b, c, _ = self._sizes
        w = expressed(out[:, 0], self.threshold, self.max_weight)
        bias = expressed(out[:, 1], self.threshold, self.max_weight)
        return SubstrateWeights(w[:a].reshape(1, n, n), bias[a + b:a + b + c].reshape(1, n),
                                w[a:a + b].reshape(1, n, 2), bias[a + b + c:].reshape(1, 2))

    def weights(self, cppns: list) -> SubstrateWeights:
        """Substrate weights ``[G, ...]`` of several CPPNs (callables on ``[N, 8]``)."""
        return SubstrateWeights.stack([self.decode(cppn(self.queries)) for cppn in cppns])
