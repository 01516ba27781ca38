"""PLUTO's ego token: attention over the six current-state scalars, with state dropout."""

from __future__ import annotations

import torch
from torch import nn

from cafe_ad.features.containers import MODEL_STATE_DIM, StateIndex

# Slots masked by state dropout in training (PLUTO: velocity, acceleration, steering), so the
# planner cannot just extrapolate the current kinematics.
DROPPABLE_SLOTS = (StateIndex.V_LONG, StateIndex.A_LONG, StateIndex.STEERING)


class StateAttentionEncoder(nn.Module):
    """``current_state`` (B, 7) -> ego token (B, D).

    Each of the first six scalars gets its own Linear(1 -> D) plus a learned slot embedding; a
    learned query attends over the six slots. In training each droppable slot is key-masked
    independently with probability ``state_dropout``.
    """

    def __init__(self, dim: int, num_heads: int, state_dropout: float) -> None:
        super().__init__()
        self.state_dropout = state_dropout
        self.weight = nn.Parameter(torch.empty(MODEL_STATE_DIM, dim))  # per-slot Linear(1 -> D)
        self.bias = nn.Parameter(torch.zeros(MODEL_STATE_DIM, dim))
        self.slot = nn.Parameter(torch.empty(MODEL_STATE_DIM, dim))
        self.query = nn.Parameter(torch.empty(1, 1, dim))
        self.attn = nn.MultiheadAttention(dim, num_heads, batch_first=True)
        self.norm = nn.LayerNorm(dim)
        for p in (self.weight, self.slot, self.query):
            nn.init.normal_(p, std=0.02)
        droppable = torch.zeros(MODEL_STATE_DIM, dtype=torch.bool)
        droppable[list(DROPPABLE_SLOTS)] = True
        self.register_buffer("droppable", droppable, persistent=False)

    def forward(self, current_state: torch.Tensor) -> torch.Tensor:
        state = current_state[:, :MODEL_STATE_DIM]
        slots = state.unsqueeze(-1) * self.weight + self.bias + self.slot  # (B, 6, D)
        key_padding = None
        if self.training and self.state_dropout > 0.0:
            drop = torch.rand(state.shape, device=state.device) < self.state_dropout
            key_padding = drop & self.droppable  # x, y, yaw slots always stay
        query = self.query.expand(state.shape[0], -1, -1)
        out, _ = self.attn(query, slots, slots, key_padding_mask=key_padding, need_weights=False)
        return self.norm(out[:, 0])
