"""A neat-python genome as a torch CPPN, evaluated on a whole grid of link coordinates at once."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import neat
import torch

__all__ = ["ACTIVATIONS", "AGGREGATIONS", "TorchCPPN"]

Tensor = torch.Tensor


def _c(z: Tensor, lo: float, hi: float) -> Tensor:
    return torch.clamp(z, lo, hi)


# neat-python's activation functions (neat/activations.py), same clamps, elementwise in torch.
ACTIVATIONS: dict[str, Callable[[Tensor], Tensor]] = {
    "sigmoid": lambda z: torch.sigmoid(_c(5.0 * z, -60.0, 60.0)),
    "tanh": lambda z: torch.tanh(_c(2.5 * z, -60.0, 60.0)),
    "sin": lambda z: torch.sin(_c(5.0 * z, -60.0, 60.0)),
    "gauss": lambda z: torch.exp(-5.0 * _c(z, -3.4, 3.4) ** 2),
    "relu": torch.relu,
    "elu": lambda z: torch.where(z > 0, z, torch.expm1(z)),
    "lelu": lambda z: torch.where(z > 0, z, 0.005 * z),
    "selu": lambda z: 1.0507009873554804934193349852946 * torch.where(
        z > 0, z, 1.6732632423543772848170429916717 * torch.expm1(z)),
    "softplus": lambda z: 0.2 * torch.log1p(torch.exp(_c(5.0 * z, -60.0, 60.0))),
    "identity": lambda z: z,
    "clamped": lambda z: _c(z, -1.0, 1.0),
    "inv": lambda z: torch.where(z == 0, torch.zeros_like(z), 1.0 / z),
    "log": lambda z: torch.log(torch.clamp(z, min=1e-7)),
    "exp": lambda z: torch.exp(_c(z, -60.0, 60.0)),
    "abs": torch.abs,
    "hat": lambda z: torch.clamp(1.0 - torch.abs(z), min=0.0),
    "square": lambda z: z * z,
    "cube": lambda z: z * z * z,
}


def _median(x: Tensor) -> Tensor:
    # neat's median2 averages the two middle values of an even count
    s, _ = torch.sort(x, dim=1)
    n = s.shape[1]
    if n % 2:
        return s[:, n // 2]
    return 0.5 * (s[:, n // 2 - 1] + s[:, n // 2])


def _maxabs(x: Tensor) -> Tensor:
    return torch.gather(x, 1, torch.argmax(torch.abs(x), dim=1, keepdim=True))[:, 0]


# Aggregations over stacked inputs [N, n_in] (neat/aggregations.py), empty inputs handled apart.
AGGREGATIONS: dict[str, Callable[[Tensor], Tensor]] = {
    "sum": lambda x: x.sum(dim=1),
    "product": lambda x: x.prod(dim=1),
    "max": lambda x: x.max(dim=1).values,
    "min": lambda x: x.min(dim=1).values,
    "maxabs": _maxabs,
    "median": _median,
    "mean": lambda x: x.mean(dim=1),
}
_EMPTY = {"product": 1.0}  # neat's value for a node without inputs (sum of [] is 0, etc.)


@dataclass(frozen=True)
class _Node:
    key: int
    activation: Callable[[Tensor], Tensor]
    aggregation: str
    bias: float
    response: float
    inputs: tuple[int, ...]
    weights: Tensor


class TorchCPPN:
    """A feed-forward neat-python genome compiled once into tensor operations.

    The node order and the pruning of nodes that cannot reach an output are exactly those of
    ``neat.nn.FeedForwardNetwork.create``; evaluating ``x[N, n_inputs]`` runs every node on
    all N queries at once.
    """

    def __init__(self, genome: neat.DefaultGenome, config: neat.Config,
                 dtype: torch.dtype = torch.float64) -> None:
        net = neat.nn.FeedForwardNetwork.create(genome, config)
        self.input_keys = list(net.input_nodes)
        self.output_keys = list(net.output_nodes)
        self.dtype = dtype
        nodes = []
        for key, _act, _agg, bias, response, links in net.node_evals:
            gene = genome.nodes[key]
            if gene.activation not in ACTIVATIONS:
                raise ValueError(f"activation {gene.activation!r} has no torch version; "
                                 f"supported: {', '.join(ACTIVATIONS)}")
            if gene.aggregation not in AGGREGATIONS:
                raise ValueError(f"aggregation {gene.aggregation!r} has no torch version; "
                                 f"supported: {', '.join(AGGREGATIONS)}")
            nodes.append(_Node(key, ACTIVATIONS[gene.activation], gene.aggregation, float(bias),
                               float(response), tuple(i for i, _ in links),
                               torch.tensor([w for _, w in links], dtype=dtype)))
        self.nodes = nodes

    def __call__(self, x: Tensor) -> Tensor:
        """Outputs ``[N, n_outputs]`` for inputs ``[N, n_inputs]``."""
        x = torch.as_tensor(x, dtype=self.dtype)
        if x.ndim != 2 or x.shape[1] != len(self.input_keys):
            raise ValueError(f"CPPN inputs must be [N, {len(self.input_keys)}], got {tuple(x.shape)}")
        values = {k: x[:, j] for j, k in enumerate(self.input_keys)}
        zeros = torch.zeros(x.shape[0], dtype=self.dtype)
        for node in self.nodes:
            if node.inputs:
                stacked = torch.stack([values[i] for i in node.inputs], dim=1) * node.weights
                s = AGGREGATIONS[node.aggregation](stacked)
            else:
                s = zeros + _EMPTY.get(node.aggregation, 0.0)
            values[node.key] = node.activation(node.bias + node.response * s)
        return torch.stack([values.get(k, zeros) for k in self.output_keys], dim=1)
