"""Loading a trained planner and planning with it (the closed-loop planners' entry point)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch

from cafe_ad.config import from_mapping
from cafe_ad.features.containers import FeatureBatch
from cafe_ad.model.config import ModelConfig
from cafe_ad.model.export import load_exported
from cafe_ad.model.planner_model import CafeModel, TrajectoryChannel
from cafe_ad.model.variants import get_variant
from cafe_ad.training.checkpoint import CKPT_SUFFIX
from cafe_ad.training.module import STATE_KEY

LIGHTNING_PREFIX = "model."  # PlannerModule holds the CafeModel as ``self.model``


def load_planner(checkpoint: Path, device: str | torch.device = "cpu") -> tuple[CafeModel, ModelConfig]:
    """The model of a ``model.pt`` or of a Lightning ``.ckpt`` of the train stage, in eval mode."""
    path = Path(checkpoint)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such checkpoint")
    if path.suffix != CKPT_SUFFIX:
        exported = load_exported(path, device)
        return exported.model, exported.model_config
    obj = torch.load(path, map_location=device, weights_only=False)  # Lightning's: RNG states, optimisers
    if STATE_KEY not in obj:
        raise ValueError(f"{path}: not a checkpoint of the train stage (no '{STATE_KEY}' entry)")
    meta = obj[STATE_KEY]
    state = {k[len(LIGHTNING_PREFIX) :]: v for k, v in obj["state_dict"].items() if k.startswith(LIGHTNING_PREFIX)}
    cfg = from_mapping(ModelConfig, meta["model_config"], source=str(path), prefix="model_config.")
    model = CafeModel(cfg, len(meta["type_names"]), get_variant(meta["variant"]))
    model.load_state_dict(state)
    return model.to(device).eval(), cfg


@dataclass(frozen=True)
class PlanResult:
    """A plan per sample, in the ego frame of its current frame.

    Attributes:
        trajectory: (B, T, 3) x, y (m), heading (rad) of the best candidate (T = 80 at 10 Hz).
        candidates: (B, R * M, T, 3) every candidate, same layout.
        scores: (B, R * M) softmax of the candidates' logits (padded lines ~0).
        ref_free: (B, T, 3) the reference-free head's trajectory.
    """

    trajectory: torch.Tensor
    candidates: torch.Tensor
    scores: torch.Tensor
    ref_free: torch.Tensor


def _xy_heading(traj: torch.Tensor) -> torch.Tensor:
    heading = torch.atan2(traj[..., TrajectoryChannel.SIN], traj[..., TrajectoryChannel.COS])
    return torch.cat([traj[..., TrajectoryChannel.X : TrajectoryChannel.Y + 1], heading[..., None]], dim=-1)


@torch.no_grad()
def plan(model: CafeModel, batch: FeatureBatch) -> PlanResult:
    """Run the (unpruned, unless ``apt.prune_at_inference``) planner on a batch."""
    prune = model.variant.apt and model.cfg.apt.prune_at_inference
    out = model(batch, prune=prune)
    b = out.logits.shape[0]
    flat = out.logits.reshape(b, -1)
    candidates = _xy_heading(out.trajectory.reshape(b, flat.shape[1], *out.trajectory.shape[3:]))
    best = flat.argmax(dim=1)
    return PlanResult(candidates[torch.arange(b), best], candidates, flat.softmax(dim=1), _xy_heading(out.ref_free))
