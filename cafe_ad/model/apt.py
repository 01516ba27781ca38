"""APT-Encoder: encoder blocks that can prune tokens by the ego's attention (CAFE-AD §3a).

A block is pre-norm attention + FFN. Its attention returns the probabilities, so that a
pruning block can rank tokens by the ego-query row (head-averaged, ego column excluded) and
keep, per group (agents, map, statics), the top k = ceil(pi_p * n_group) on the *padded* group
size. The kept order is [ego, agents, map, statics], each group sorted by descending attention;
padded tokens are ranked last explicitly (score -inf), not only through their ~0 attention.
Pruning happens after the attention sub-layer and before that block's FFN, as released.

Attention-level pruning: after a pruning block, every query keeps, per group, only the keys whose
head-averaged attention is >= its k-th largest, k = ceil(ratio * n_group) on the pre-pruning
group size; ego and cross-group entries stay 1. The multiplicative mask is used by later blocks.
With ratio == pi_p, k equals the number of kept tokens of the group, so the mask is all ones:
the released setting is a no-op (tests/model/test_apt.py checks this).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from fractions import Fraction

import torch
from torch import nn

from cafe_ad.features.containers import AgentBatch
from cafe_ad.model.layers import DropPath

# The released attention normaliser: (exp(a - max) * mask + EPS / N) / (sum + EPS), which keeps
# rows finite when the mask removes every key (prune_block.Attention).
ATTENTION_EPS = 1e-6
EGO_POSITION = 0  # the ego token leads the sequence and is never pruned


def kept_count(n: int, ratio: float) -> int:
    """ceil(ratio * n) computed on the decimal ratio exactly (0.7 * 10 is 7, not 8)."""
    return math.ceil(Fraction(str(ratio)) * n)


@dataclass(frozen=True)
class TokenGroups:
    """Token counts after the ego, in sequence order: [ego, agents, map, static]."""

    agents: int
    map: int
    static: int

    @property
    def sizes(self) -> tuple[int, int, int]:
        return (self.agents, self.map, self.static)

    @property
    def total(self) -> int:
        """Sequence length including the ego token."""
        return 1 + self.agents + self.map + self.static

    def starts(self) -> tuple[int, int, int]:
        """Sequence position of each group's first token."""
        return (1, 1 + self.agents, 1 + self.agents + self.map)


@dataclass(frozen=True)
class KeptTokens:
    """Original indices of the tokens still in the sequence, per group, in sequence order.

    Attributes:
        agent: (B, ka) int64 index among the non-ego agents (agent row = index + 1).
        map: (B, km) int64 polygon index.
        static: (B, ks) int64 static-object index.
    """

    agent: torch.Tensor
    map: torch.Tensor
    static: torch.Tensor

    @staticmethod
    def identity(batch: int, groups: TokenGroups, device: torch.device) -> "KeptTokens":
        def ar(n: int) -> torch.Tensor:
            return torch.arange(n, device=device).expand(batch, n)

        return KeptTokens(ar(groups.agents), ar(groups.map), ar(groups.static))

    @property
    def groups(self) -> TokenGroups:
        return TokenGroups(self.agent.shape[1], self.map.shape[1], self.static.shape[1])

    def compose(self, local: tuple[torch.Tensor, torch.Tensor, torch.Tensor]) -> "KeptTokens":
        """Apply a later block's per-group indices (which index the already-pruned lists)."""
        a, m, s = local
        return KeptTokens(self.agent.gather(1, a), self.map.gather(1, m), self.static.gather(1, s))

    def agent_rows(self) -> torch.Tensor:
        """(B, 1 + ka) rows of the agent arrays: the ego row 0, then the kept agents."""
        ego = self.agent.new_zeros(self.agent.shape[0], 1)  # not zeros_like(agent[:, :1]): ka may be 0
        return torch.cat([ego, self.agent + 1], dim=1)

    def gather_agents(self, agents: AgentBatch) -> AgentBatch:
        """The agent arrays reordered like the tokens: rows [ego, kept agents...] (B, 1 + ka, ...).

        Every per-agent field is gathered (targets, the full-length valid mask, velocity, shape,
        category, present), so losses can pair prediction i with row i + 1.
        """
        rows = self.agent_rows()
        changes = {}
        for f in dataclasses.fields(agents):
            value = getattr(agents, f.name)
            index = rows.view(*rows.shape, *([1] * (value.ndim - 2))).expand(*rows.shape, *value.shape[2:])
            changes[f.name] = value.gather(1, index)
        return dataclasses.replace(agents, **changes)


def select_tokens(
    ego_attention: torch.Tensor, key_padding: torch.Tensor, groups: TokenGroups, keep_ratio: float
) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor, torch.Tensor]]:
    """Rank and keep tokens per group.

    Args:
        ego_attention: (B, N) head-averaged attention of the ego query over all N tokens.
        key_padding: (B, N) bool, True where a token has no data.
        groups: the group sizes of the current sequence (N = groups.total).
        keep_ratio: pi_p.

    Returns:
        order: (B, N') sequence positions of the kept tokens, ego first.
        local: per-group (B, k_g) indices into the group, sorted by descending attention.
    """
    score = ego_attention.masked_fill(key_padding, float("-inf"))
    order = [torch.full_like(score[:, :1], EGO_POSITION, dtype=torch.long)]
    local = []
    for start, size in zip(groups.starts(), groups.sizes):
        k = kept_count(size, keep_ratio)
        idx = torch.topk(score[:, start : start + size], k, dim=1, sorted=True).indices  # (B, k)
        local.append(idx)
        order.append(idx + start)
    return torch.cat(order, dim=1), (local[0], local[1], local[2])


def attention_keep_mask(
    mean_attention: torch.Tensor, groups_before: TokenGroups, groups_after: TokenGroups, ratio: float
) -> torch.Tensor:
    """(B, N', N') multiplicative key mask of attention-level pruning on the kept tokens.

    ``mean_attention`` is the head-averaged attention among the kept tokens (B, N', N').
    """
    mask = torch.ones_like(mean_attention)
    for start, kept, size in zip(groups_after.starts(), groups_after.sizes, groups_before.sizes):
        if kept == 0:
            continue
        k = min(kept_count(size, ratio), kept)
        block = mean_attention[:, :, start : start + kept]
        kth = torch.topk(block, k, dim=-1).values[..., -1:]
        mask[:, :, start : start + kept] = (block >= kth).to(mask.dtype)
    return mask


class Attention(nn.Module):
    """Multi-head self-attention that also returns its probabilities (B, h, N, N)."""

    def __init__(self, dim: int, num_heads: int, qkv_bias: bool) -> None:
        super().__init__()
        self.num_heads = num_heads
        self.scale = (dim // num_heads) ** -0.5
        self.qkv = nn.Linear(dim, 3 * dim, bias=qkv_bias)
        self.proj = nn.Linear(dim, dim)

    def forward(
        self, x: torch.Tensor, key_padding: torch.Tensor, attn_mask: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        b, n, d = x.shape
        qkv = self.qkv(x).view(b, n, 3, self.num_heads, d // self.num_heads).permute(2, 0, 3, 1, 4)
        q, k, v = qkv[0], qkv[1], qkv[2]  # (B, h, N, d_h)
        logits = (q @ k.transpose(-2, -1)) * self.scale  # (B, h, N, N)
        logits = logits.masked_fill(key_padding[:, None, None, :], float("-inf"))
        e = (logits - logits.amax(dim=-1, keepdim=True)).exp()
        if attn_mask is not None:
            e = e * attn_mask[:, None]
        probs = (e + ATTENTION_EPS / n) / (e.sum(dim=-1, keepdim=True) + ATTENTION_EPS)
        out = (probs @ v).transpose(1, 2).reshape(b, n, d)
        return self.proj(out), probs


@dataclass(frozen=True)
class PruneRequest:
    """What a pruning block needs: the group sizes and the two keep ratios."""

    groups: TokenGroups
    keep_ratio: float
    attention_keep_ratio: float | None  # None: no attention-level pruning


@dataclass(frozen=True)
class BlockOutput:
    """A block's result; the pruning fields are None when the block did not prune."""

    x: torch.Tensor  # (B, N', D)
    key_padding: torch.Tensor  # (B, N') bool
    attn_mask: torch.Tensor | None  # (B, N', N') float
    local: tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None  # per-group kept indices
    groups: TokenGroups | None  # group sizes after pruning


class Block(nn.Module):
    """Pre-norm transformer block (attention + GELU MLP, DropPath) that may prune tokens."""

    def __init__(self, dim: int, num_heads: int, mlp_ratio: float, drop_path: float, qkv_bias: bool) -> None:
        super().__init__()
        self.norm1 = nn.LayerNorm(dim)
        self.attn = Attention(dim, num_heads, qkv_bias)
        self.norm2 = nn.LayerNorm(dim)
        hidden = int(dim * mlp_ratio)
        self.mlp = nn.Sequential(nn.Linear(dim, hidden), nn.GELU(), nn.Linear(hidden, dim))
        self.drop_path = DropPath(drop_path)

    def attend(
        self, x: torch.Tensor, key_padding: torch.Tensor, attn_mask: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The attention sub-layer: (B, N, D) x + drop_path(attn) and the (B, h, N, N) probabilities.

        Split from ``forward`` so a plain and a pruned pass can share it (``SceneEncoder.prefix``).
        """
        h, probs = self.attn(self.norm1(x), key_padding, attn_mask)
        return x + self.drop_path(h), probs

    def finish(
        self,
        x: torch.Tensor,
        probs: torch.Tensor,
        key_padding: torch.Tensor,
        attn_mask: torch.Tensor | None,
        prune: PruneRequest | None,
    ) -> BlockOutput:
        """The rest of the block after ``attend``: optional pruning, then the FFN."""
        local = groups = None
        if prune is not None:
            mean = probs.mean(dim=1)  # (B, N, N) head average
            order, local = select_tokens(mean[:, EGO_POSITION], key_padding, prune.groups, prune.keep_ratio)
            groups = TokenGroups(*(t.shape[1] for t in local))
            x = x.gather(1, order.unsqueeze(-1).expand(-1, -1, x.shape[-1]))
            key_padding = key_padding.gather(1, order)
            if prune.attention_keep_ratio is None:
                attn_mask = None
            else:
                rows = mean.gather(1, order.unsqueeze(-1).expand(-1, -1, mean.shape[-1]))
                kept = rows.gather(2, order.unsqueeze(1).expand(-1, order.shape[1], -1))
                attn_mask = attention_keep_mask(kept, prune.groups, groups, prune.attention_keep_ratio)
        x = x + self.drop_path(self.mlp(self.norm2(x)))
        return BlockOutput(x, key_padding, attn_mask, local, groups)

    def forward(
        self,
        x: torch.Tensor,
        key_padding: torch.Tensor,
        attn_mask: torch.Tensor | None,
        prune: PruneRequest | None,
    ) -> BlockOutput:
        x, probs = self.attend(x, key_padding, attn_mask)
        return self.finish(x, probs, key_padding, attn_mask, prune)
