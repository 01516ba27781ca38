"""The scene encoder: [ego, agents, map, static] tokens + pose embedding through (APT) blocks."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn

from cafe_ad.features.containers import FeatureBatch
from cafe_ad.model.agent_encoder import AgentEncoder
from cafe_ad.model.apt import Block, KeptTokens, PruneRequest, TokenGroups
from cafe_ad.model.config import ModelConfig
from cafe_ad.model.ego_encoder import StateAttentionEncoder
from cafe_ad.model.embedding import FourierEmbedding
from cafe_ad.model.map_encoder import MapEncoder
from cafe_ad.model.static_encoder import StaticEncoder

POSE_DIM = 3  # (x, y, heading) of every token's positional embedding


def wrap_angle(angle: torch.Tensor) -> torch.Tensor:
    """Radians to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class EncoderOutput:
    """Encoded scene.

    Attributes:
        x: (B, N', D) normalised tokens [ego, kept agents, kept map, kept static].
        key_padding: (B, N') bool, True for tokens without data (gathered with the pruning).
        kept: original indices of the tokens in ``x`` per group (identity when not pruned).
    """

    x: torch.Tensor
    key_padding: torch.Tensor
    kept: KeptTokens

    @property
    def groups(self) -> TokenGroups:
        return self.kept.groups


@dataclass(frozen=True)
class PruneSettings:
    """How one forward pass prunes: None ratios mean no pruning of that kind."""

    keep_ratio: float | None
    attention_keep_ratio: float | None


class SceneEncoder(nn.Module):
    """Tokenise a ``FeatureBatch`` and run the encoder blocks.

    ``qkv_bias`` is True for PLUTO's blocks (nn.MultiheadAttention has an in-projection bias)
    and False for CAFE-AD's prune blocks, matching both releases' parameter counts.
    """

    def __init__(self, cfg: ModelConfig, qkv_bias: bool) -> None:
        super().__init__()
        d, f = cfg.dim, cfg.fourier_frequencies
        self.current_index = cfg.history_steps - 1
        self.prune_after = frozenset(cfg.apt.prune_after_blocks)
        self.ego = StateAttentionEncoder(d, cfg.num_heads, cfg.state_dropout)
        self.agents = AgentEncoder(cfg.agent_encoder, d, cfg.history_steps)
        self.map = MapEncoder(d, cfg.points_hidden, f)
        self.static = StaticEncoder(d, f)
        self.pose = FourierEmbedding(POSE_DIM, d, f)
        rates = torch.linspace(0.0, cfg.drop_path, cfg.encoder_depth).tolist()
        self.blocks = nn.ModuleList(Block(d, cfg.num_heads, cfg.mlp_ratio, r, qkv_bias) for r in rates)
        self.norm = nn.LayerNorm(d)

    def tokens(self, batch: FeatureBatch) -> tuple[torch.Tensor, torch.Tensor, TokenGroups]:
        """(B, N, D) embedded tokens with pose embedding, (B, N) key padding, the group sizes."""
        t = self.current_index
        ag, mp, st = batch.agents, batch.map, batch.static_objects
        x = torch.cat(
            [self.ego(batch.current_state).unsqueeze(1), self.agents(ag), self.map(mp), self.static(st)], dim=1
        )
        poses = torch.cat(
            [
                torch.cat([ag.position[:, :, t], ag.heading[:, :, t, None]], dim=-1),  # ego row included
                mp.polygon_center,
                torch.cat([st.position, st.heading.unsqueeze(-1)], dim=-1),
            ],
            dim=1,
        )
        poses = torch.cat([poses[..., :2], wrap_angle(poses[..., 2:])], dim=-1)
        x = x + self.pose(poses)
        ego_pad = torch.zeros_like(ag.valid_mask[:, :1, t])
        key_padding = torch.cat(
            [ego_pad, ~ag.valid_mask[:, 1:, t], ~mp.valid_mask.any(dim=-1), ~st.valid_mask], dim=1
        )
        groups = TokenGroups(ag.position.shape[1] - 1, mp.point_position.shape[1], st.position.shape[1])
        return x, key_padding, groups

    def forward(self, batch: FeatureBatch, prune: PruneSettings) -> EncoderOutput:
        x, key_padding, groups = self.tokens(batch)
        kept = KeptTokens.identity(x.shape[0], groups, x.device)
        attn_mask = None
        for i, block in enumerate(self.blocks):
            request = None
            if prune.keep_ratio is not None and i in self.prune_after:
                request = PruneRequest(kept.groups, prune.keep_ratio, prune.attention_keep_ratio)
            out = block(x, key_padding, attn_mask, request)
            x, key_padding, attn_mask = out.x, out.key_padding, out.attn_mask
            if out.local is not None:
                kept = kept.compose(out.local)
        return EncoderOutput(self.norm(x), key_padding, kept)
