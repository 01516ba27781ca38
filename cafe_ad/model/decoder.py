"""PLUTO's planning decoder: R reference lines x M longitudinal modes of ego trajectories."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import torch
from torch import nn

from cafe_ad.features.containers import ReferenceLineBatch
from cafe_ad.model.config import TRAJECTORY_FRAMES
from cafe_ad.model.embedding import FourierEmbedding
from cafe_ad.model.layers import mlp, safe_key_padding
from cafe_ad.model.line_frame import to_ego_frame
from cafe_ad.model.map_encoder import PointsEncoder

REF_POINT_CHANNELS = 6  # position - first point 2, vector 2, cos/sin orientation 2
POSE_DIM = 3  # first pose (x, y, heading) of each line
STATE_CHANNELS = 2  # each of the loc / yaw / vel heads emits 2 numbers per step
PADDED_LINE_LOGIT = -1e6  # PLUTO fills the logits of padded lines with this before the argmax
LINE_AXIS = 1  # the R axis of every ReferenceLineBatch field


def at_least_one_line(lines: ReferenceLineBatch) -> ReferenceLineBatch:
    """``lines`` with one all-padded row when the batch has none (R = 0), else ``lines`` itself.

    So every sample has R' = max(R, 1) candidate rows: the argmax of ``plan`` and the losses'
    target gather always find one. A padded row has no valid point, so its logits are
    ``PADDED_LINE_LOGIT`` and the losses exclude it, exactly like a per-sample padded line.
    """
    if lines.valid_mask.shape[LINE_AXIS] > 0:
        return lines
    changes = {}
    for f in dataclasses.fields(lines):
        value = getattr(lines, f.name)
        shape = list(value.shape)
        shape[LINE_AXIS] = 1
        changes[f.name] = value.new_zeros(shape)  # zeros; the masks False
    return dataclasses.replace(lines, **changes)


@dataclass(frozen=True)
class LineQueries:
    """The half of the decoder that does not read the encoder tokens (shareable between passes).

    Attributes:
        q: (B, R', M, D) initial queries Linear([line embedding; mode embedding]), R' = max(R, 1).
        line_padding: (B, R') bool, True for lines without a valid point.
        line_position: (B, R', L, 2) and ``line_valid`` (B, R', L): the lines' points, for a
            decoder that regresses along them (``trajectory_frame: reference_line``).
    """

    q: torch.Tensor
    line_padding: torch.Tensor
    line_position: torch.Tensor
    line_valid: torch.Tensor


class DecoderLayer(nn.Module):
    """Pre-norm: attention across R (per mode), across M (per line, + m_pos on q and k),
    cross-attention to the encoder tokens, FFN."""

    def __init__(self, dim: int, num_heads: int, mlp_ratio: float, dropout: float) -> None:
        super().__init__()

        def attn() -> nn.MultiheadAttention:
            return nn.MultiheadAttention(dim, num_heads, dropout=dropout, batch_first=True)

        self.r_attn, self.m_attn, self.cross = attn(), attn(), attn()
        self.norms = nn.ModuleList(nn.LayerNorm(dim) for _ in range(4))
        hidden = int(dim * mlp_ratio)
        self.ffn = nn.Sequential(
            nn.Linear(dim, hidden), nn.ReLU(inplace=True), nn.Dropout(dropout), nn.Linear(hidden, dim)
        )
        self.dropout = nn.Dropout(dropout)

    def forward(
        self,
        q: torch.Tensor,
        line_padding: torch.Tensor,
        m_pos: torch.Tensor,
        memory: torch.Tensor,
        memory_padding: torch.Tensor,
    ) -> torch.Tensor:
        b, r, m, d = q.shape
        # across reference lines, one sequence per mode
        x = q.transpose(1, 2).reshape(b * m, r, d)
        h = self.norms[0](x)
        pad = safe_key_padding(line_padding).repeat_interleave(m, dim=0)
        x = x + self.dropout(self.r_attn(h, h, h, key_padding_mask=pad, need_weights=False)[0])
        # across modes, one sequence per line
        x = x.view(b, m, r, d).transpose(1, 2).reshape(b * r, m, d)
        h = self.norms[1](x)
        x = x + self.dropout(self.m_attn(h + m_pos, h + m_pos, h, need_weights=False)[0])
        # cross-attention to the (possibly pruned) encoder tokens
        x = x.view(b, r * m, d)
        h = self.norms[2](x)
        mem_pad = safe_key_padding(memory_padding)
        x = x + self.dropout(self.cross(h, memory, memory, key_padding_mask=mem_pad, need_weights=False)[0])
        x = x + self.dropout(self.ffn(self.norms[3](x)))
        return x.view(b, r, m, d)


class PlanningDecoder(nn.Module):
    """Reference lines + encoder tokens -> trajectories (B, R, M, T, 6) and logits (B, R, M).

    Trajectory channels: x, y, cos(heading), sin(heading), vx, vy in the ego frame, whatever
    ``trajectory_frame`` the heads regress in (``ego``: PLUTO's; ``reference_line``: arc length,
    offset and the tangent-frame heading / velocity along each candidate's line,
    ``cafe_ad.model.line_frame``). Logits of padded lines are ``PADDED_LINE_LOGIT``. A batch without lines gets one padded line
    (``at_least_one_line``). ``forward`` = ``decode(line_queries(lines), ...)``; two passes over
    one batch can share ``line_queries``.
    """

    def __init__(
        self,
        dim: int,
        num_heads: int,
        depth: int,
        num_modes: int,
        future_steps: int,
        mlp_ratio: float,
        dropout: float,
        points_hidden: tuple[int, int],
        n_frequencies: int,
        trajectory_frame: str,
    ) -> None:
        super().__init__()
        if trajectory_frame not in TRAJECTORY_FRAMES:
            raise ValueError(f"trajectory_frame {trajectory_frame!r}: expected one of {TRAJECTORY_FRAMES}")
        self.future_steps = future_steps
        self.trajectory_frame = trajectory_frame
        self.line_points = PointsEncoder(REF_POINT_CHANNELS, points_hidden, dim)
        self.line_pose = FourierEmbedding(POSE_DIM, dim, n_frequencies)
        self.mode_embedding = nn.Embedding(num_modes, dim)
        self.m_pos = nn.Parameter(torch.zeros(1, num_modes, dim))
        nn.init.normal_(self.m_pos, std=0.02)
        self.query = nn.Linear(2 * dim, dim)
        self.layers = nn.ModuleList(DecoderLayer(dim, num_heads, mlp_ratio, dropout) for _ in range(depth))
        self.cat_x = nn.Linear(2 * dim, dim)
        out = future_steps * STATE_CHANNELS
        self.loc, self.yaw, self.vel = (mlp([dim, 2 * dim, out]) for _ in range(3))
        self.pi = mlp([dim, 2 * dim, 1])

    def embed_lines(self, lines: ReferenceLineBatch) -> torch.Tensor:
        """(B, R, D) reference-line embeddings."""
        pos, orient = lines.position, lines.orientation
        feats = torch.cat(
            [pos - pos[:, :, :1], lines.vector, torch.stack([orient.cos(), orient.sin()], dim=-1)], dim=-1
        )
        b, r, length, c = feats.shape
        emb = self.line_points(feats.reshape(b * r, length, c), lines.valid_mask.reshape(b * r, length))
        first_pose = torch.cat([pos[:, :, 0], orient[:, :, :1]], dim=-1)
        return emb.view(b, r, self.line_points.dim) + self.line_pose(first_pose)

    def line_queries(self, lines: ReferenceLineBatch) -> LineQueries:
        """Initial queries of ``lines`` (padded to at least one line, ``at_least_one_line``)."""
        lines = at_least_one_line(lines)
        r_emb = self.embed_lines(lines)
        b, r, d = r_emb.shape
        m = self.mode_embedding.num_embeddings
        q = self.query(
            torch.cat([r_emb.unsqueeze(2).expand(b, r, m, d), self.mode_embedding.weight.expand(b, r, m, d)], dim=-1)
        )
        return LineQueries(q, ~lines.valid_mask.any(dim=-1), lines.position, lines.valid_mask)

    def decode(
        self, queries: LineQueries, memory: torch.Tensor, memory_padding: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The layers and heads on (B, N, D) encoder tokens with (B, N) key padding."""
        q, line_padding = queries.q, queries.line_padding
        b, r, m, d = q.shape
        for layer in self.layers:
            q = layer(q, line_padding, self.m_pos, memory, memory_padding)
        q = self.cat_x(torch.cat([q, memory[:, 0, None, None].expand(b, r, m, d)], dim=-1))
        steps = (b, r, m, self.future_steps, STATE_CHANNELS)
        loc, yaw, vel = self.loc(q).view(steps), self.yaw(q).view(steps), self.vel(q).view(steps)
        if self.trajectory_frame == "reference_line":
            trajectory = to_ego_frame(loc, yaw, vel, queries.line_position, queries.line_valid)
        else:
            trajectory = torch.cat([loc, yaw, vel], dim=-1)
        logits = self.pi(q).squeeze(-1).masked_fill(line_padding.unsqueeze(-1), PADDED_LINE_LOGIT)
        return trajectory, logits

    def forward(
        self, lines: ReferenceLineBatch, memory: torch.Tensor, memory_padding: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, R', M, T, 6) trajectories and (B, R', M) logits, R' = max(R, 1)."""
        return self.decode(self.line_queries(lines), memory, memory_padding)
