"""Agent history encoder: 20 difference steps x 9 channels -> one token per agent.

PLUTO encodes agent histories with NATTEN's neighbourhood-attention transformer (NAT) and an
FPN. ``natten`` cannot be installed here, so this is a plain-torch substitute with the same
inputs, outputs and level structure:

- Conv1d stem (9 -> stem_dim, k = 3);
- levels of pre-norm transformer blocks (global attention over the level's few steps instead of
  NAT's 3/3/5-step neighbourhoods; at 20/10/5 steps the windows cover most of the sequence),
  with a stride-2 Conv1d between levels (length 20 -> 10 -> 5);
- FPN: k = 3 lateral convs to D, top-down linear upsampling with addition, an output conv;
  the token is the last (current) step of the finest level.

Features per history step t (PLUTO's ``to_vector`` differences, zeroed where a pair is invalid):
d position (2), d velocity (2), cos/sin of d heading (2), shape (2), the pair-valid flag (1).
"""

from __future__ import annotations

import enum

import torch
import torch.nn.functional as F
from torch import nn

from cafe_ad.features.containers import AgentBatch, AgentCategory
from cafe_ad.model.config import AgentEncoderConfig


class HistoryChannel(enum.IntEnum):
    """Channels of the history difference features (the Conv1d stem's input)."""

    DX = 0
    DY = 1
    DVX = 2
    DVY = 3
    COS_DPSI = 4
    SIN_DPSI = 5
    WIDTH = 6
    LENGTH = 7
    PAIR_VALID = 8


HISTORY_CHANNELS = len(HistoryChannel)
CONV_KERNEL = 3  # PLUTO's stem, downsampling and FPN kernels


def history_features(agents: AgentBatch, history_frames: int) -> torch.Tensor:
    """(B, A, H-1, 9) difference features of the first ``history_frames`` frames of every agent."""
    pos = agents.position[:, :, :history_frames]
    vel = agents.velocity[:, :, :history_frames]
    head = agents.heading[:, :, :history_frames]
    valid = agents.valid_mask[:, :, :history_frames]
    pair = (valid[:, :, 1:] & valid[:, :, :-1]).unsqueeze(-1)  # (B, A, H-1, 1)
    dpsi = head[:, :, 1:] - head[:, :, :-1]
    feats = torch.cat(
        [
            pos[:, :, 1:] - pos[:, :, :-1],
            vel[:, :, 1:] - vel[:, :, :-1],
            torch.stack([dpsi.cos(), dpsi.sin()], dim=-1),
            agents.shape[:, :, 1:history_frames],
            pair.float(),
        ],
        dim=-1,
    )
    return feats * pair


class _Level(nn.Module):
    """Optional stride-2 downsampling conv, then pre-norm transformer blocks over time."""

    def __init__(self, in_dim: int, dim: int, depth: int, heads: int, mlp_ratio: float, downsample: bool) -> None:
        super().__init__()
        stride = 2 if downsample else 1
        self.down = (
            nn.Conv1d(in_dim, dim, CONV_KERNEL, stride=stride, padding=CONV_KERNEL // 2)
            if downsample or in_dim != dim
            else nn.Identity()
        )
        self.blocks = nn.ModuleList(
            nn.TransformerEncoderLayer(
                dim, heads, int(dim * mlp_ratio), dropout=0.0, activation="gelu", batch_first=True, norm_first=True
            )
            for _ in range(depth)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.down(x).transpose(1, 2)  # (N, T, C)
        for block in self.blocks:
            x = block(x)
        return x.transpose(1, 2)  # (N, C, T)


class AgentHistoryEncoder(nn.Module):
    """(N, 9, H-1) history features -> (N, D) tokens."""

    def __init__(self, cfg: AgentEncoderConfig, dim: int) -> None:
        super().__init__()
        self.stem = nn.Conv1d(HISTORY_CHANNELS, cfg.stem_dim, CONV_KERNEL, padding=CONV_KERNEL // 2)
        in_dims = (cfg.stem_dim, *cfg.level_dims[:-1])
        self.levels = nn.ModuleList(
            _Level(i, d, n, h, cfg.mlp_ratio, downsample=k > 0)
            for k, (i, d, n, h) in enumerate(zip(in_dims, cfg.level_dims, cfg.level_depths, cfg.level_heads))
        )
        self.lateral = nn.ModuleList(nn.Conv1d(d, dim, CONV_KERNEL, padding=CONV_KERNEL // 2) for d in cfg.level_dims)
        self.fpn_out = nn.Conv1d(dim, dim, CONV_KERNEL, padding=CONV_KERNEL // 2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.stem(x)
        outs = []
        for level in self.levels:
            x = level(x)
            outs.append(x)
        top = self.lateral[-1](outs[-1])
        for k in range(len(outs) - 2, -1, -1):  # top-down pathway
            lat = self.lateral[k](outs[k])
            top = lat + F.interpolate(top, size=lat.shape[-1], mode="linear", align_corners=False)
        return self.fpn_out(top)[..., -1]  # the current step


class AgentEncoder(nn.Module):
    """Tokens of the non-ego agents: history encoder + category embedding.

    ``agents`` (B, A, ...) -> (B, A-1, D); rows without data are computed and left to the
    key-padding mask. A = 1 (no agent but the ego) gives (B, 0, D).
    """

    def __init__(self, cfg: AgentEncoderConfig, dim: int, history_frames: int) -> None:
        super().__init__()
        self.history_frames, self.dim = history_frames, dim
        self.history = AgentHistoryEncoder(cfg, dim)
        self.category = nn.Embedding(len(AgentCategory), dim)

    def forward(self, agents: AgentBatch) -> torch.Tensor:
        feats = history_features(agents, self.history_frames)[:, 1:]  # (B, N, H-1, 9)
        b, n, t, c = feats.shape
        # explicit D: a batch without non-ego agents (n = 0) has no elements to infer it from
        tokens = self.history(feats.reshape(b * n, t, c).transpose(1, 2)).view(b, n, self.dim)
        return tokens + self.category(agents.category[:, 1:])
