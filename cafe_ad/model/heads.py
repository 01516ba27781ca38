"""The non-planning heads: agent prediction, the reference-free trajectory, hidden projection."""

from __future__ import annotations

import torch
from torch import nn

from cafe_ad.model.layers import mlp

PAIR = 2  # loc, yaw (cos, sin) and velocity are each 2 numbers per step
REF_FREE_CHANNELS = 4  # x, y, cos, sin


class AgentPredictor(nn.Module):
    """(B, K, D) agent tokens -> (B, K, T, 6): [dx, dy, cos, sin, vx, vy] relative to each
    agent's current position (PLUTO: three MLPs for loc, yaw, velocity)."""

    def __init__(self, dim: int, future_steps: int) -> None:
        super().__init__()
        self.future_steps = future_steps
        self.loc, self.yaw, self.vel = (mlp([dim, 2 * dim, future_steps * PAIR]) for _ in range(3))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, k, _ = x.shape
        shape = (b, k, self.future_steps, PAIR)
        return torch.cat([self.loc(x).view(shape), self.yaw(x).view(shape), self.vel(x).view(shape)], dim=-1)


class RefFreeHead(nn.Module):
    """Ego token (B, D) -> (B, T, 4) [x, y, cos, sin]: the candidate without a reference line."""

    def __init__(self, dim: int, future_steps: int) -> None:
        super().__init__()
        self.future_steps = future_steps
        self.net = mlp([dim, 2 * dim, future_steps * REF_FREE_CHANNELS])

    def forward(self, ego: torch.Tensor) -> torch.Tensor:
        return self.net(ego).view(ego.shape[0], self.future_steps, REF_FREE_CHANNELS)


class HiddenProjection(nn.Module):
    """Ego token (B, D) -> (B, D) for the contrastive loss: Linear–ReLU–Linear."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.net = nn.Sequential(nn.Linear(dim, dim), nn.ReLU(inplace=True), nn.Linear(dim, dim))

    def forward(self, ego: torch.Tensor) -> torch.Tensor:
        return self.net(ego)
