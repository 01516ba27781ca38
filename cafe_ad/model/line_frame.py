"""Trajectories decoded along their reference line (``model.trajectory_frame: reference_line``).

PLUTO's heads regress every candidate in the ego frame, so the decoder has to rebuild the
line's geometry from its pooled embedding; with little training the plans under-turn (the
study world's 2,000-step PLUTO turned 7 m of the expert's 23 m on turning samples) while the
expert stays within 0.32 m of its target line at 8 s in 90% of them. Here the heads emit, per
step, the arc length s along the candidate's own line and the signed lateral offset l (left
positive), a heading and a velocity in the line's tangent frame at s; ``to_ego_frame`` maps them
to the ego frame, so every consumer (losses, metrics, simulation, post-processing) sees the
same (x, y, cos, sin, vx, vy) trajectories as with ``ego``.

The line is the polyline of ``ReferenceLineBatch.position`` with a valid prefix of points.
Beyond either end it is extended along its first / last segment. A line without a valid
segment runs from its first point along the ego's x axis (a padded row, all zeros, is the ego
frame itself: s = x, l = y).
"""

from __future__ import annotations

import torch

MIN_SEGMENT_M = 1e-6  # shorter segments have no usable tangent


def _segments(position: torch.Tensor, valid: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Start arc length (.., L-1), unit tangent (.., L-1, 2) and count of valid segments (..)."""
    delta = position[..., 1:, :] - position[..., :-1, :]
    seg_valid = valid[..., 1:] & valid[..., :-1]
    length = delta.norm(dim=-1) * seg_valid
    usable = length > MIN_SEGMENT_M
    unit = delta / length.clamp(min=MIN_SEGMENT_M).unsqueeze(-1)
    ego_x = torch.zeros_like(unit)
    ego_x[..., 0] = 1.0
    unit = torch.where(usable.unsqueeze(-1), unit, ego_x)
    start = torch.cumsum(length, dim=-1) - length
    return start, unit, seg_valid.sum(dim=-1)


def along_line(
    position: torch.Tensor, valid: torch.Tensor, s: torch.Tensor, lateral: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Points at arc length ``s`` and offset ``lateral`` of each line, and the tangent there.

    Args:
        position: (..., L, 2) line points (m); ``valid`` (..., L) bool, a prefix of each line.
        s, lateral: (..., Q) arc lengths from the line's first point and left offsets (m).

    Returns:
        (..., Q, 2) points and (..., Q, 2) unit tangents, in the frame of ``position``.
    """
    start, unit, n_seg = _segments(position, valid)
    last = (n_seg - 1).clamp(min=0).unsqueeze(-1)  # (..., 1)
    # the segment whose start is the last one <= s; its start is non-decreasing along the line
    idx = torch.searchsorted(start.contiguous(), s.contiguous(), right=True) - 1
    idx = torch.minimum(idx.clamp(min=0), last)
    origin = torch.gather(position[..., :-1, :], -2, idx.unsqueeze(-1).expand(*idx.shape, 2))
    tangent = torch.gather(unit, -2, idx.unsqueeze(-1).expand(*idx.shape, 2))
    ds = s - torch.gather(start, -1, idx)
    normal = torch.stack([-tangent[..., 1], tangent[..., 0]], dim=-1)
    return origin + ds.unsqueeze(-1) * tangent + lateral.unsqueeze(-1) * normal, tangent


def rotate(pair: torch.Tensor, tangent: torch.Tensor) -> torch.Tensor:
    """(..., 2) vectors given in the tangent frame, rotated into the frame of ``tangent``."""
    c, s = tangent[..., 0], tangent[..., 1]
    a, b = pair[..., 0], pair[..., 1]
    return torch.stack([c * a - s * b, s * a + c * b], dim=-1)


def to_ego_frame(
    loc: torch.Tensor, yaw: torch.Tensor, vel: torch.Tensor, position: torch.Tensor, valid: torch.Tensor
) -> torch.Tensor:
    """Line-frame head outputs -> (B, R, M, T, 6) [x, y, cos, sin, vx, vy] in the ego frame.

    Args:
        loc, yaw, vel: (B, R, M, T, 2): (s, l), (cos, sin) and (v_along, v_left) relative to
            the tangent at s.
        position: (B, R, L, 2) and ``valid`` (B, R, L): the candidates' reference lines.
    """
    b, r, m, t, _ = loc.shape
    s = loc[..., 0].reshape(b, r, m * t)
    lateral = loc[..., 1].reshape(b, r, m * t)
    xy, tangent = along_line(position, valid, s, lateral)
    xy, tangent = xy.view(b, r, m, t, 2), tangent.view(b, r, m, t, 2)
    return torch.cat([xy, rotate(yaw, tangent), rotate(vel, tangent)], dim=-1)
