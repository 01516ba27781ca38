"""The scene encoder: [ego, agents, map, static] tokens + pose embedding through (APT) blocks."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from cafe_ad.features.containers import FeatureBatch
from cafe_ad.geometry import wrap_angle
from cafe_ad.model.agent_encoder import AgentEncoder
from cafe_ad.model.apt import Block, KeptTokens, PruneRequest, TokenGroups
from cafe_ad.model.config import ModelConfig
from cafe_ad.model.ego_encoder import StateAttentionEncoder
from cafe_ad.model.embedding import FourierEmbedding
from cafe_ad.model.map_encoder import MapEncoder
from cafe_ad.model.static_encoder import StaticEncoder

POSE_DIM = 3  # (x, y, heading) of every token's positional embedding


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
class EncoderPrefix:
    """An encoder pass stopped inside block ``split_block``: after its attention sub-layer
    (residual added), before its pruning point and FFN.

    Attributes:
        x: (B, N, D) un-normalised tokens (all N tokens: nothing is pruned yet).
        probs: (B, h, N, N) that attention's probabilities (the pruning ranking's input); None
            when ``split_block`` is the depth (every block ran, ``x`` is the last block's output).
        key_padding: (B, N) bool, True for tokens without data.
        groups: the token group sizes.
        split_block: index of the block that is half done (or the depth).
    """

    x: torch.Tensor
    probs: torch.Tensor | None
    key_padding: torch.Tensor
    groups: TokenGroups
    split_block: int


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
        self.current_index = cfg.history_frames - 1
        self.prune_after = frozenset(cfg.apt.prune_after_blocks)
        self.ego = StateAttentionEncoder(d, cfg.num_heads, cfg.state_dropout)
        self.agents = AgentEncoder(cfg.agent_encoder, d, cfg.history_frames)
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
        key_padding = torch.cat([ego_pad, ~ag.valid_mask[:, 1:, t], ~mp.valid_mask.any(dim=-1), ~st.valid_mask], dim=1)
        groups = TokenGroups(ag.position.shape[1] - 1, mp.point_position.shape[1], st.position.shape[1])
        return x, key_padding, groups

    @property
    def first_prune_block(self) -> int:
        """The first block that prunes in a pruned pass (the depth when none does)."""
        return min(self.prune_after, default=len(self.blocks))

    def _request(self, i: int, kept: KeptTokens, prune: PruneSettings) -> PruneRequest | None:
        if prune.keep_ratio is None or i not in self.prune_after:
            return None
        return PruneRequest(kept.groups, prune.keep_ratio, prune.attention_keep_ratio)

    def forward(self, batch: FeatureBatch, prune: PruneSettings) -> EncoderOutput:
        x, key_padding, groups = self.tokens(batch)
        kept = KeptTokens.identity(x.shape[0], groups, x.device)
        attn_mask = None
        for i, block in enumerate(self.blocks):
            out = block(x, key_padding, attn_mask, self._request(i, kept, prune))
            x, key_padding, attn_mask = out.x, out.key_padding, out.attn_mask
            if out.local is not None:
                kept = kept.compose(out.local)
        return EncoderOutput(self.norm(x), key_padding, kept)

    def prefix(self, batch: FeatureBatch, split_block: int) -> EncoderPrefix:
        """Tokens, blocks ``[0, split_block)`` and the attention sub-layer of ``split_block``.

        Every pass, pruned or not, computes exactly this up to the first pruning point, so a plain
        and a pruned pass can branch from one prefix (``resume``) split at ``first_prune_block``;
        unpruned passes can share any prefix. ``split_block == depth`` runs every block.
        """
        if not 0 <= split_block <= len(self.blocks):
            raise ValueError(f"split_block {split_block} outside 0..{len(self.blocks)}")
        x, key_padding, groups = self.tokens(batch)
        for block in self.blocks[:split_block]:
            x = block(x, key_padding, None, None).x  # no block before the first pruning one prunes
        probs = None
        if split_block < len(self.blocks):
            x, probs = self.blocks[split_block].attend(x, key_padding, None)
        return EncoderPrefix(x, probs, key_padding, groups, split_block)

    def resume(self, prefix: EncoderPrefix, prune: PruneSettings) -> EncoderOutput:
        """Finish a pass from ``prefix`` (which it leaves untouched, so it can be resumed twice).

        Same operations as ``forward`` (which equals ``resume(prefix(batch, 0), prune)``), but
        the split block's module hooks fire only for its attention (the block runs in two halves).
        """
        if prune.keep_ratio is not None and prefix.split_block > self.first_prune_block:
            raise ValueError(
                f"a pruned pass cannot resume at block {prefix.split_block}, after the first pruning "
                f"block {self.first_prune_block}"
            )
        x, key_padding, attn_mask = prefix.x, prefix.key_padding, None
        kept = KeptTokens.identity(x.shape[0], prefix.groups, x.device)
        for i in range(prefix.split_block, len(self.blocks)):
            block, request = self.blocks[i], self._request(i, kept, prune)
            if i == prefix.split_block:
                out = block.finish(x, prefix.probs, key_padding, attn_mask, request)
            else:
                out = block(x, key_padding, attn_mask, request)
            x, key_padding, attn_mask = out.x, out.key_padding, out.attn_mask
            if out.local is not None:
                kept = kept.compose(out.local)
        return EncoderOutput(self.norm(x), key_padding, kept)
