"""Small building blocks shared by the encoders, the decoder and the heads."""

from __future__ import annotations

import torch
from torch import nn

# Large finite stand-in for -inf where a max over an empty set must stay finite.
NEG_LARGE = -1e6


def mlp(dims: list[int], *, norm: str = "ln") -> nn.Sequential:
    """Linear–Norm–ReLU stacks ending in a plain Linear: ``dims = [in, hidden..., out]``.

    ``norm`` is "ln" (LayerNorm), "bn" (BatchNorm1d over the last axis of a 2-D input) or "none".
    """
    layers: list[nn.Module] = []
    for i in range(len(dims) - 2):
        layers.append(nn.Linear(dims[i], dims[i + 1]))
        if norm == "ln":
            layers.append(nn.LayerNorm(dims[i + 1]))
        elif norm == "bn":
            layers.append(nn.BatchNorm1d(dims[i + 1]))
        layers.append(nn.ReLU(inplace=True))
    layers.append(nn.Linear(dims[-2], dims[-1]))
    return nn.Sequential(*layers)


class DropPath(nn.Module):
    """Stochastic depth: zero a whole residual branch per sample with probability ``p``."""

    def __init__(self, p: float) -> None:
        super().__init__()
        self.p = p

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.training or self.p == 0.0:
            return x
        keep = 1.0 - self.p
        shape = (x.shape[0],) + (1,) * (x.ndim - 1)
        return x * x.new_empty(shape).bernoulli_(keep) / keep


def safe_key_padding(key_padding: torch.Tensor) -> torch.Tensor:
    """Unmask rows whose every key is padded, so attention over them gives no NaN.

    Their outputs are garbage by construction; callers mask them out downstream.
    """
    all_padded = key_padding.all(dim=-1, keepdim=True)
    return key_padding & ~all_padded


def masked_max(x: torch.Tensor, valid: torch.Tensor, dim: int) -> torch.Tensor:
    """Max over ``dim`` of ``x`` where ``valid`` (broadcast over the last axis); 0 if none valid."""
    filled = x.masked_fill(~valid.unsqueeze(-1), NEG_LARGE)
    out = filled.max(dim=dim).values
    return out.masked_fill(~valid.any(dim=dim).unsqueeze(-1), 0.0)
