"""``PlannerModule``: CAFE-AD's training loop (method §3c) as a LightningModule.

Manual optimisation with two optimisers:
- the planner AdamW on ``model.planner_parameters()`` (decay on Linear / Conv / attention
  weights only) with the per-epoch WarmupCos schedule, stepped at every epoch end;
- the classifier AdamW (CSFI variants), stepped every step on CE(scenario_logits, labels);
  the logits are computed on *detached* encoder tokens, so L_CE never reaches the encoder.

Planner loss per step:
- ``pluto``: L(E) of one unpruned pass; ``apt``: one pruned pass;
- ``csfi`` / ``cafe`` during the ``warmup_epochs``: L(E) of the unpruned pass;
- afterwards ½(L(E) + L(E')) with E' the pruned (``cafe``) or unpruned (``csfi``) pass with
  CSFI at pi_o = ``relevance_quantile(step)``, ``step`` counting post-warm-up steps.

The two losses share one backward: L_CE only reaches the classifier and the planner loss never
does, so the sum gives each optimiser exactly its own gradient (and one DDP reduction per step).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F

from cafe_ad.model.config import ModelConfig
from cafe_ad.model.csfi import CsfiInputs
from cafe_ad.model.losses import LossTerms, future_state, planner_loss
from cafe_ad.model.planner_model import CafeModel, PlannerOutput
from cafe_ad.model.schedule import lr_scheduler, parameter_groups, relevance_quantile
from cafe_ad.model.variants import get_variant
from cafe_ad.training.checkpoint import capture_rng_state, restore_rng_state
from cafe_ad.training.config import TrainConfig
from cafe_ad.training.data import TrainBatch
from cafe_ad.training.ddp import gather_objects
from cafe_ad.training.metrics import OpenLoopAccumulator, horizon_steps, mode_shares
from cafe_ad.training.mode_stats import mode_target

STATE_KEY = "cafe_ad"  # our entries in the Lightning checkpoint
PASS_E, PASS_E_PRIME = "e", "e_prime"  # L(E) and L(E') in the logged names


def generator_seed(seed: int, rank: int) -> int:
    """A distinct CSFI generator seed per DDP rank."""
    return int(np.random.SeedSequence([seed, rank]).generate_state(1, dtype=np.uint64)[0] >> 1)


class PlannerModule(L.LightningModule):
    """Trains one variant.

    Args:
        model_cfg / train_cfg: the ``model:`` and ``train:`` sections. variant: its name.
        type_names: scenario types by id (the classifier's classes).
        dominant: (n_types,) bool, the dominant (above-average) types CSFI augments.
        cost_map_resolution_m: the cache's (None without cost maps: no collision loss).
        dt_s: the feature frame interval (metric horizons in steps).
    """

    def __init__(
        self,
        model_cfg: ModelConfig,
        train_cfg: TrainConfig,
        variant: str,
        type_names: list[str],
        dominant: torch.Tensor,
        cost_map_resolution_m: float | None,
        dt_s: float,
    ) -> None:
        super().__init__()
        self.automatic_optimization = False
        self.model_cfg, self.train_cfg, self.type_names = model_cfg, train_cfg, list(type_names)
        self.model = CafeModel(model_cfg, len(type_names), get_variant(variant))
        self.register_buffer("dominant", dominant.to(torch.bool), persistent=False)
        self.cost_map_resolution_m, self.dt_s = cost_map_resolution_m, dt_s
        self.relevance_step = 0  # pi_o's counter: post-warm-up planner steps
        self.csfi_generator = torch.Generator().manual_seed(generator_seed(model_cfg.csfi_seed, 0))
        self.val_metrics: dict[str, float] = {}
        self.val_modes: dict[str, list[float]] = mode_shares({})  # target / chosen mode shares
        self._val: OpenLoopAccumulator | None = None

    @property
    def variant(self):
        return self.model.variant

    def setup(self, stage: str) -> None:
        self.csfi_generator.manual_seed(generator_seed(self.model_cfg.csfi_seed, self.global_rank))

    def transfer_batch_to_device(self, batch: TrainBatch, device: torch.device, dataloader_idx: int) -> TrainBatch:
        return batch.to(device, non_blocking=True)

    # --- optimisation -----------------------------------------------------------------------

    def configure_optimizers(self):
        o = self.train_cfg.optim
        planner_ids = {id(p) for p in self.model.planner_parameters()}
        groups = [
            {**g, "params": [p for p in g["params"] if id(p) in planner_ids]}
            for g in parameter_groups(self.model, o.weight_decay)
        ]
        # foreach: one multi-tensor kernel per op over the ~320 parameter tensors instead of a Python
        # loop (torch picks it on CUDA only); the same updates bit for bit (tests/training/test_module.py)
        planner = torch.optim.AdamW(groups, lr=o.lr, foreach=True)
        optimizers = [planner]
        if self.model.classifier is not None:
            optimizers.append(
                torch.optim.AdamW(parameter_groups(self.model.classifier, o.weight_decay), lr=o.lr, foreach=True)
            )
        return optimizers, [lr_scheduler(planner, o)]

    def planner_steps(self) -> int:
        """Planner optimiser steps taken (Lightning's global_step counts both optimisers)."""
        opts = self.optimizers()
        opt = (opts[0] if isinstance(opts, list) else opts).optimizer
        first = next((opt.state[p] for g in opt.param_groups for p in g["params"] if p in opt.state), None)
        return int(first["step"]) if first is not None else 0

    def in_warmup(self) -> bool:
        return self.current_epoch < self.train_cfg.optim.warmup_epochs

    def planner_passes(self, batch: TrainBatch) -> list[tuple[str, PlannerOutput, LossTerms]]:
        """The forward passes of this step and their losses (see the module docstring)."""
        fb, v = batch.features, self.variant
        if v.csfi and not self.in_warmup():
            q = relevance_quantile(self.relevance_step, self.model_cfg.relevance_schedule)
            csfi = CsfiInputs(fb.meta.type_id, self.dominant, q, self.csfi_generator)
            # E and E' share the encoder prefix up to the first pruning point when
            # model.share_encoder_prefix is set (see CafeModel.forward_pair), else two full passes.
            out_e, out_e_prime = self.model.forward_pair(fb, csfi)
            passes = [(PASS_E, out_e), (PASS_E_PRIME, out_e_prime)]
        else:
            passes = [(PASS_E, self.model(fb, prune=v.apt and not v.csfi))]
        return [(name, out, self._loss(out, batch)) for name, out in passes]

    def _loss(self, out: PlannerOutput, batch: TrainBatch) -> LossTerms:
        return planner_loss(out, batch.features, self.model_cfg, batch.triplet, self.cost_map_resolution_m)

    def training_step(self, batch: TrainBatch, batch_idx: int) -> torch.Tensor:
        opts = self.optimizers()
        opts = opts if isinstance(opts, list) else [opts]
        passes = self.planner_passes(batch)
        loss = torch.stack([terms.total for _, _, terms in passes]).mean()
        logs = {f"train/{name}/{k}": val for name, _, terms in passes for k, val in terms.as_floats().items()}
        total = loss
        labels = batch.features.meta.type_id
        logits = passes[-1][1].scenario_logits
        if logits is not None:
            ce = F.cross_entropy(logits, labels)
            total = total + ce
            logs["train/classifier_ce"] = float(ce.detach())
            logs["train/classifier_acc"] = float((logits.argmax(1) == labels).float().mean())
        for opt in opts:
            opt.zero_grad()
        self.manual_backward(total)
        for opt in opts:
            opt.step()
        if len(passes) > 1:
            logs["train/pi_o"] = relevance_quantile(self.relevance_step, self.model_cfg.relevance_schedule)
            self.relevance_step += 1
        logs["train/passes"] = float(len(passes))
        logs["train/lr"] = opts[0].param_groups[0]["lr"]
        self.log("train/loss", loss.detach(), prog_bar=True, batch_size=batch.anchors)
        self.log_dict(logs, batch_size=batch.anchors)
        return loss.detach()

    def on_train_epoch_end(self) -> None:
        self.lr_schedulers().step()

    # --- validation -------------------------------------------------------------------------

    def on_validation_epoch_start(self) -> None:
        steps = horizon_steps(self.train_cfg.metric_horizons_s, self.dt_s, self.model_cfg.future_steps)
        self._val = OpenLoopAccumulator(self.train_cfg.metric_horizons_s, steps, len(self.type_names))

    def validation_step(self, batch: TrainBatch, batch_idx: int) -> None:
        fb = batch.features
        out = self.model(fb, prune=False)
        state, valid = future_state(fb.agents, self.model_cfg.history_frames, self.model_cfg.future_steps)
        # the model's own line mask: (B, R') with R' >= 1 even for a batch without reference lines
        target = mode_target(fb, self.model_cfg)
        self._val.update(out, state[:, 0, :, :2], valid[:, 0], out.line_valid, fb.meta.type_id, target)
        terms = planner_loss(out, fb, self.model_cfg, None, self.cost_map_resolution_m)
        self.log("val/loss", terms.total, batch_size=fb.batch_size, sync_dist=True)

    def on_validation_epoch_end(self) -> None:
        state = {
            k: self.trainer.strategy.reduce(v.to(self.device), reduce_op="sum")
            for k, v in sorted(self._val.state().items())
        }
        self.val_metrics = OpenLoopAccumulator.compute_from(
            state, self.type_names, max(self.train_cfg.metric_horizons_s)
        )
        self.val_modes = mode_shares(state)
        overall = {f"val/{k}": v for k, v in self.val_metrics.items() if "/" not in k}
        if overall:
            self.log_dict(overall, rank_zero_only=True)

    # --- exact resume -----------------------------------------------------------------------

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        # every rank's RNG and CSFI-generator state; a collective: Lightning dumps the checkpoint on
        # every rank and rank 0 writes it, so a multi-process run resumes each rank on its own
        # streams. BatchNorm running statistics stay rank 0's (the exported model's): restoring
        # rank 1's own at train start was tried and did not take effect under DDP
        ranks = gather_objects({"rng": capture_rng_state(), "csfi_generator": self.csfi_generator.get_state()})
        checkpoint[STATE_KEY] = {
            "rng": ranks[0]["rng"],
            "csfi_generator": ranks[0]["csfi_generator"],
            "ranks": ranks,
            "relevance_step": self.relevance_step,
            "model_config": dataclasses.asdict(self.model_cfg),
            "train_config": dataclasses.asdict(self.train_cfg),
            "variant": self.variant.name,
            "type_names": self.type_names,
            "dominant": self.dominant.cpu().tolist(),
        }

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        """Each rank takes its own saved states when the world size is the one saved; otherwise
        (or from a single-process checkpoint) rank 0's RNG states and, on the other ranks, a CSFI
        stream of their own (``generator_seed`` of the seed and rank, offset by the step)."""
        state = checkpoint[STATE_KEY]
        self.relevance_step = int(state["relevance_step"])
        ranks = state.get("ranks")
        rank = self.global_rank
        if ranks is not None and len(ranks) == self.trainer.world_size:
            restore_rng_state(ranks[rank]["rng"])
            self.csfi_generator.set_state(ranks[rank]["csfi_generator"])
            return
        restore_rng_state(state["rng"])
        if rank == 0:
            self.csfi_generator.set_state(state["csfi_generator"])
        else:
            self.csfi_generator.manual_seed(generator_seed(self.model_cfg.csfi_seed + self.relevance_step, rank))
