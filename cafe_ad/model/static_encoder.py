"""Static-object tokens (czone signs, barriers, cones, generic objects)."""

from __future__ import annotations

import torch
from torch import nn

from cafe_ad.features.containers import StaticBatch, StaticCategory
from cafe_ad.model.embedding import FourierEmbedding


class StaticEncoder(nn.Module):
    """``StaticBatch`` -> (B, S, D): FE(2) of (width, length) + a category embedding.

    The pose enters through the encoder's shared positional embedding.
    """

    def __init__(self, dim: int, n_frequencies: int) -> None:
        super().__init__()
        self.shape = FourierEmbedding(2, dim, n_frequencies)
        self.category = nn.Embedding(len(StaticCategory), dim)

    def forward(self, static: StaticBatch) -> torch.Tensor:
        return self.shape(static.shape) + self.category(static.category)
