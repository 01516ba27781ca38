"""PLUTO's training objective (CAFE-AD §4), on a ``PlannerOutput`` and its ``FeatureBatch``.

L = w_reg L_reg + w_cls L_cls + w_pred L_pred + w_contrast L_contrast + w_collision L_collision
    + w_ref_free L_ref_free. With a triplet batch ([anchors; positives; negatives], B each),
every term but the contrastive one uses the anchors and positives only. A sample without a
reference line (every line padded, or R = 0) has no valid plan: it is left out of the
regression, classification and collision terms (its other terms still count).

Agent targets follow the encoder's kept agents (``out.kept``): the same indices that pruned and
re-sorted the agent tokens gather the agent rows, so prediction i is compared with agent i.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from cafe_ad.features.containers import AgentBatch, FeatureBatch, PoseIndex, ProjectionIndex
from cafe_ad.model.collision import collision_loss
from cafe_ad.model.config import ModelConfig
from cafe_ad.model.decoder import at_least_one_line
from cafe_ad.model.planner_model import PlannerOutput, TrajectoryChannel


@dataclass(frozen=True)
class TripletLayout:
    """A contrastive batch packed as [anchors; positives; negatives], B samples each.

    Attributes:
        negative_valid: (B,) bool, a negative could be generated for that anchor.
    """

    negative_valid: torch.Tensor

    @property
    def size(self) -> int:
        return int(self.negative_valid.shape[0])


@dataclass(frozen=True)
class LossTerms:
    """Scalar loss terms (0-dim tensors) and their weighted sum ``total``."""

    reg: torch.Tensor
    cls: torch.Tensor
    pred: torch.Tensor
    contrast: torch.Tensor
    collision: torch.Tensor
    ref_free: torch.Tensor
    total: torch.Tensor

    def as_floats(self) -> dict[str, float]:
        """For logging."""
        return {
            k: float(getattr(self, k).detach())
            for k in ("reg", "cls", "pred", "contrast", "collision", "ref_free", "total")
        }


def future_state(agents: AgentBatch, history_frames: int, future_steps: int) -> tuple[torch.Tensor, torch.Tensor]:
    """(B, A, T, 6) [dx, dy, cos, sin, vx, vy] targets of every agent row and (B, A, T) valid."""
    target = agents.target
    psi = target[..., PoseIndex.HEADING]
    vel = agents.velocity[:, :, history_frames : history_frames + future_steps]
    state = torch.cat([target[..., : PoseIndex.Y + 1], psi.cos()[..., None], psi.sin()[..., None], vel], dim=-1)
    return state, agents.valid_mask[:, :, history_frames : history_frames + future_steps]


def assign_modes(
    proj: torch.Tensor, line_points_valid: torch.Tensor, valid: torch.Tensor, num_modes: int, mode_interval_m: float
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """PLUTO's target candidate: r* (B,), m* (B,) and (B,) "has a reference line".

    Args:
        proj: (B, R, K, 2) ``reference_lines.future_projection``.
        line_points_valid: (B, R, L) ``reference_lines.valid_mask``.
        valid: (B, T) bool, the ego's future steps that are supervised.

    Endpoint e = clamp(#valid future steps // steps per projection, 0, K - 1); r* is the valid
    line with the smallest |lateral| projection at e, m* = clamp(floor(s / interval), 0, M - 1).
    """
    k = proj.shape[2]
    steps_per_projection = valid.shape[-1] // k
    endpoint = (valid.sum(dim=-1) // steps_per_projection).clamp(0, k - 1)  # (B,)
    b = torch.arange(proj.shape[0], device=proj.device)
    at_end = proj[b, :, endpoint]  # (B, R, 2)
    line_valid = line_points_valid.any(dim=-1)
    lateral = at_end[..., ProjectionIndex.LATERAL].abs().masked_fill(~line_valid, float("inf"))
    r_star = lateral.argmin(dim=1)
    arc = at_end[b, r_star, ProjectionIndex.ARC_LENGTH]
    m_star = torch.floor(arc / mode_interval_m).long().clamp(0, num_modes - 1)
    return r_star, m_star, line_valid.any(dim=1)


def _masked_smooth_l1(pred: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """SmoothL1 summed over the last axis, averaged over the valid entries of ``valid``."""
    per_step = F.smooth_l1_loss(pred, target, reduction="none").sum(dim=-1)
    return (per_step * valid).sum() / valid.sum().clamp(min=1)


def contrastive_loss(hidden: torch.Tensor, triplet: TripletLayout, temperature: float) -> torch.Tensor:
    """InfoNCE over [h_a . h_p, h_a . h_n] / temperature, label 0, valid negatives only."""
    h = F.normalize(hidden, dim=-1)
    a, p, n = h.split(triplet.size)
    logits = torch.stack([(a * p).sum(-1), (a * n).sum(-1)], dim=-1) / temperature
    ce = F.cross_entropy(logits, torch.zeros_like(triplet.negative_valid, dtype=torch.long), reduction="none")
    keep = triplet.negative_valid.to(ce.dtype)
    return (ce * keep).sum() / keep.sum().clamp(min=1)


def planner_loss(
    out: PlannerOutput,
    batch: FeatureBatch,
    cfg: ModelConfig,
    triplet: TripletLayout | None,
    cost_map_resolution_m: float | None,
) -> LossTerms:
    """All terms of the objective. ``cost_map_resolution_m`` is the cache's (None: no cost maps)."""
    n = 2 * triplet.size if triplet is not None else batch.batch_size  # supervised rows
    h, t = cfg.history_frames, cfg.future_steps
    agents = out.kept.gather_agents(batch.agents)
    state, valid = future_state(agents, h, t)
    state, valid = state[:n], valid[:n]
    zero = out.trajectory.new_zeros(())

    ego_state, ego_valid = state[:, 0], valid[:, 0].float()
    lines = at_least_one_line(batch.reference_lines)  # the decoder's R' = max(R, 1) rows
    r_star, m_star, has_line = assign_modes(
        lines.future_projection[:n], lines.valid_mask[:n], valid[:, 0], cfg.num_modes, cfg.mode_interval_m
    )
    rows = torch.arange(n, device=r_star.device)
    best = out.trajectory[:n][rows, r_star, m_star]  # (n, T, 6)
    line_w = has_line.float()
    reg = _masked_smooth_l1(best, ego_state, ego_valid * line_w[:, None])
    target_index = r_star * cfg.num_modes + m_star
    ce = F.cross_entropy(out.logits[:n].reshape(n, -1), target_index, reduction="none")
    cls = (ce * line_w).sum() / line_w.sum().clamp(min=1)

    agent_valid = valid[:, 1:].float() * agents.present[:n, 1:, None]
    pred = _masked_smooth_l1(out.agent_prediction[:n], state[:, 1:], agent_valid)
    ref_free = _masked_smooth_l1(out.ref_free[:n], ego_state[..., : TrajectoryChannel.SIN + 1], ego_valid)

    contrast = contrastive_loss(out.hidden, triplet, cfg.loss.contrast_temperature) if triplet is not None else zero
    collision = zero
    if batch.cost_map is not None and cost_map_resolution_m is not None:
        # only real plans: a sample without a reference line has no supervised candidate
        planned = best[has_line]
        heading = torch.atan2(planned[..., TrajectoryChannel.SIN], planned[..., TrajectoryChannel.COS])
        collision = collision_loss(
            planned[..., : TrajectoryChannel.Y + 1], heading, batch.cost_map[:n][has_line], cost_map_resolution_m,
            cfg.loss.collision_circle_margin_m,
        )  # fmt: skip
    w = cfg.loss.weights
    total = (
        w["reg"] * reg + w["cls"] * cls + w["pred"] * pred + w["contrast"] * contrast
        + w["collision"] * collision + w["ref_free"] * ref_free
    )  # fmt: skip
    return LossTerms(reg, cls, pred, contrast, collision, ref_free, total)
