"""Schedules: the CSFI quantile pi_o (per optimiser step) and WarmupCos LR (per epoch)."""

from __future__ import annotations

import math

import torch

from cafe_ad.model.config import OptimConfig, RelevanceScheduleConfig

TENTHS = 10  # pi_o is computed in integer tenths


def relevance_quantile(step: int, cfg: RelevanceScheduleConfig) -> float:
    """pi_o at post-warm-up step ``step``: 0.9, 0.8, ..., 0.5 held ``steps_per_value`` each, repeat.

    The release subtracts 0.1 in floating point and resets when the value drops *below* 0.5;
    since 0.9 - 4 x 0.1 = 0.5000000000000001 > 0.5, it holds 0.5 twice, realising a 600-step
    cycle with 0.5 held for 200 steps. We deliberately compute in integer tenths, so the cycle
    is exactly 5 x 100 = 500 steps with every value held 100 steps.
    """
    n_values = (cfg.start_tenths - cfg.floor_tenths) // cfg.step_tenths + 1
    k = (step // cfg.steps_per_value) % n_values
    return (cfg.start_tenths - k * cfg.step_tenths) / TENTHS


def warmup_cos_lr(epoch: int, cfg: OptimConfig) -> float:
    """Learning rate of ``epoch``: lr (e + 1) / W for e < W, then cosine from lr to min_lr."""
    if epoch < cfg.warmup_epochs:
        return cfg.lr * (epoch + 1) / cfg.warmup_epochs
    span = cfg.epochs - cfg.warmup_epochs
    progress = min(epoch - cfg.warmup_epochs, span) / span
    return cfg.min_lr + 0.5 * (cfg.lr - cfg.min_lr) * (1.0 + math.cos(math.pi * progress))


def lr_scheduler(optimizer: torch.optim.Optimizer, cfg: OptimConfig) -> torch.optim.lr_scheduler.LambdaLR:
    """A per-epoch ``LambdaLR`` realising ``warmup_cos_lr`` (the optimiser's base lr = cfg.lr)."""
    return torch.optim.lr_scheduler.LambdaLR(optimizer, lambda e: warmup_cos_lr(e, cfg) / cfg.lr)


def parameter_groups(model: torch.nn.Module, weight_decay: float) -> list[dict]:
    """AdamW groups: decay on Linear / Conv / attention weights only (PLUTO's rule)."""
    decay_types = (torch.nn.Linear, torch.nn.Conv1d, torch.nn.MultiheadAttention)
    decay, no_decay = [], []
    for module in model.modules():
        for name, p in module.named_parameters(recurse=False):
            weight = name.endswith("weight") or name == "in_proj_weight"
            (decay if isinstance(module, decay_types) and weight else no_decay).append(p)
    return [{"params": decay, "weight_decay": weight_decay}, {"params": no_decay, "weight_decay": 0.0}]
