"""Networks as stacked weights: K independent MLPs in one module, one batched matmul per layer.

A population of teams, FCP checkpoints or MEP members is one `StackedMLP` with a leading member
dimension, so training or evaluating all of them costs one forward pass:

    x (K, N, in) -> [bmm + bias, tanh]* -> (K, N, out)

Member k's output depends only on member k's weights and inputs (a test checks it against K separate
`torch.nn.Sequential` MLPs).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from typing import cast

import torch
from torch import nn


class StackedMLP(nn.Module):
    """K independent MLPs `in -> hidden... -> out` with tanh activations, applied with `torch.baddbmm`."""

    def __init__(self, members: int, sizes: list[int], *, out_gain: float = 1.0) -> None:
        super().__init__()
        self.members, self.sizes = members, list(sizes)
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for i, (fan_in, fan_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
            gain = out_gain if i == len(sizes) - 2 else math.sqrt(2)
            weight = torch.empty(members, fan_in, fan_out)
            for k in range(members):  # orthogonal init per member, as in CleanRL's PPO
                nn.init.orthogonal_(weight[k].T, gain=gain)
            self.weights.append(nn.Parameter(weight))
            self.biases.append(nn.Parameter(torch.zeros(members, 1, fan_out)))

    def layers(self) -> Iterator[tuple[torch.Tensor, torch.Tensor]]:
        """(weight, bias) of every layer, in order.

        Read from the lists' parameter dicts: iterating an `nn.ParameterList` costs about 15 us a pass
        (index arithmetic per item), a sixth of a rollout step's small forward pass.
        """
        weights = cast("Iterable[torch.Tensor]", self.weights._parameters.values())  # every entry is set
        biases = cast("Iterable[torch.Tensor]", self.biases._parameters.values())
        return zip(weights, biases, strict=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Apply member k to `x[k]`: (K, N, in) -> (K, N, out)."""
        last = len(self.weights) - 1
        for i, (weight, bias) in enumerate(self.layers()):
            x = torch.baddbmm(bias, x, weight)
            if i < last:
                x = torch.tanh(x)
        return x

    def forward_members(self, index: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        """Apply member `index[j]` to `x[j]`: (J,) and (J, N, in) -> (J, N, out); members may repeat."""
        last = len(self.weights) - 1
        for i, (weight, bias) in enumerate(self.layers()):
            x = torch.baddbmm(bias[index], x, weight[index])
            if i < last:
                x = torch.tanh(x)
        return x

    def member(self, k: int) -> dict[str, torch.Tensor]:
        """The weights of one member, as a plain state dict (for export)."""
        return {
            **{f"weight_{i}": w[k].detach().clone() for i, w in enumerate(self.weights)},
            **{f"bias_{i}": b[k].detach().clone() for i, b in enumerate(self.biases)},
        }

    @classmethod
    def from_state_dict(cls, state: dict[str, torch.Tensor]) -> StackedMLP:
        """Rebuild a module from its `state_dict()` (shapes are read from the tensors)."""
        layers = sum(1 for key in state if key.startswith("weights."))
        sizes = [state["weights.0"].shape[1]] + [state[f"weights.{i}"].shape[2] for i in range(layers)]
        module = cls(state["weights.0"].shape[0], sizes)
        module.load_state_dict(state)
        return module

    @classmethod
    def from_members(cls, members: list[dict[str, torch.Tensor]]) -> StackedMLP:
        """Stack exported members (all of one shape) back into one module."""
        layers = sum(1 for key in members[0] if key.startswith("weight_"))
        sizes = [members[0]["weight_0"].shape[0]] + [members[0][f"weight_{i}"].shape[1] for i in range(layers)]
        module = cls(len(members), sizes)
        with torch.no_grad():
            for i in range(layers):
                module.weights[i].copy_(torch.stack([m[f"weight_{i}"] for m in members]))
                module.biases[i].copy_(torch.stack([m[f"bias_{i}"] for m in members]))
        return module
