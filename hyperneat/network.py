"""Batched substrate networks as a controller: ``act(obs[B, R, I]) -> actions[B, R, 2]`` in torch."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from hyperneat.substrate import SubstrateWeights

__all__ = ["SubstrateController", "steepened_sigmoid"]


def steepened_sigmoid(x: torch.Tensor) -> torch.Tensor:
    """``1 / (1 + e^(−4.9x))``, the hidden and output activation."""
    return torch.sigmoid(4.9 * x)


class SubstrateController:
    """``G`` substrate networks driving ``B`` worlds: world ``b`` runs genome ``genome_of[b]``.

    Every robot of a world runs the same network; ``flags[G, I]`` zero the inputs of sensors
    switched off (morphology 5). All worlds and robots are one batched matrix product.
    """

    def __init__(self, weights: SubstrateWeights, genome_of: Sequence[int] | np.ndarray,
                 flags: np.ndarray | None = None, dtype: torch.dtype = torch.float32) -> None:
        idx = torch.as_tensor(np.asarray(genome_of, dtype=np.int64))
        self.w_ih = weights.w_ih.to(dtype)[idx]
        self.b_h = weights.b_h.to(dtype)[idx][:, None, :]
        self.w_ho = weights.w_ho.to(dtype)[idx]
        self.b_o = weights.b_o.to(dtype)[idx][:, None, :]
        self.mask = None
        if flags is not None:
            self.mask = torch.as_tensor(np.asarray(flags, dtype=np.float32)).to(dtype)[idx][:, None, :]
        self.dtype = dtype
        self.n_worlds = len(idx)

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Wheel outputs ``[B, R, 2]`` in [0, 1] for observations ``[B, R, I]``."""
        x = torch.from_numpy(np.ascontiguousarray(obs)).to(self.dtype)
        if x.shape[0] != self.n_worlds or x.shape[2] != self.w_ih.shape[1]:
            raise ValueError(f"observations must be [{self.n_worlds}, R, {self.w_ih.shape[1]}], "
                             f"got {tuple(x.shape)}")
        if self.mask is not None:
            x = x * self.mask
        with torch.no_grad():
            h = steepened_sigmoid(torch.bmm(x, self.w_ih) + self.b_h)
            out = steepened_sigmoid(torch.bmm(h, self.w_ho) + self.b_o)
        return out.numpy().astype(np.float64)
