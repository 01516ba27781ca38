"""PLUTO's Fourier embedding of continuous scalars (positions, headings, sizes, speeds)."""

from __future__ import annotations

import math

import torch
from torch import nn


class FourierEmbedding(nn.Module):
    """FE(n, D, F): embed ``n`` scalars into one D-vector.

    Per scalar c: [cos 2 pi f c, sin 2 pi f c, c] with F learned frequencies f, then
    Linear(2F + 1, D)–LN–ReLU–Linear; the n per-scalar vectors are summed, then LN–ReLU–Linear.

    Input (..., n) float32 -> output (..., D).
    """

    def __init__(self, n_inputs: int, dim: int, n_frequencies: int) -> None:
        super().__init__()
        self.frequencies = nn.Embedding(n_inputs, n_frequencies)
        self.per_input = nn.ModuleList(
            nn.Sequential(
                nn.Linear(2 * n_frequencies + 1, dim), nn.LayerNorm(dim), nn.ReLU(inplace=True), nn.Linear(dim, dim)
            )
            for _ in range(n_inputs)
        )
        self.out = nn.Sequential(nn.LayerNorm(dim), nn.ReLU(inplace=True), nn.Linear(dim, dim))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        phase = 2.0 * math.pi * x.unsqueeze(-1) * self.frequencies.weight  # (..., n, F)
        feats = torch.cat([phase.cos(), phase.sin(), x.unsqueeze(-1)], dim=-1)  # (..., n, 2F+1)
        summed = sum(layer(feats[..., i, :]) for i, layer in enumerate(self.per_input))
        return self.out(summed)
