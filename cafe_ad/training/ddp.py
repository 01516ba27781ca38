"""Multi-process training (DDP) made checkable: per-rank state gathered, digests compared.

DDP keeps the parameters of every rank identical (the same initial broadcast, one all-reduced
gradient and one identical optimiser step per step); each rank draws its own CSFI partners and
lambdas (``generator_seed(seed, rank)``). ``RankConsistency`` checks both at the end of training
and the train stage writes its report into the metrics json, so a run on 4 GPUs states that its
ranks agreed. ``gather_objects`` is also what the checkpoint uses to keep every rank's RNG state.
"""

from __future__ import annotations

import hashlib
from typing import Any, Iterable

import lightning as L
import torch
import torch.distributed as dist


def world_size() -> int:
    return dist.get_world_size() if dist.is_available() and dist.is_initialized() else 1


def gather_objects(obj: Any) -> list[Any]:
    """Every rank's ``obj`` in rank order (a collective: all ranks must call it); [obj] alone."""
    if world_size() == 1:
        return [obj]
    out: list[Any] = [None] * world_size()
    dist.all_gather_object(out, obj)
    return out


def tensor_digest(named: Iterable[tuple[str, torch.Tensor]]) -> str:
    """sha256 over the names and exact bytes of the tensors (sorted by name)."""
    h = hashlib.sha256()
    for name, t in sorted(named, key=lambda kv: kv[0]):
        h.update(name.encode())
        h.update(t.detach().cpu().contiguous().reshape(-1).view(torch.uint8).numpy().tobytes())
    return h.hexdigest()


class RankConsistency(L.Callback):
    """After ``fit``: ``report`` = {world_size, params_identical, rank_local_buffers,
    csfi_generators_distinct, ranks: [{params, buffers, csfi_generator} digests per rank]}."""

    def __init__(self) -> None:
        self.report: dict[str, Any] | None = None

    def on_train_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        model = pl_module.model
        buffers = dict(model.named_buffers())
        per_buffer = gather_objects({k: tensor_digest([(k, v)]) for k, v in buffers.items()})
        mine = {
            "params": tensor_digest(model.named_parameters()),
            "buffers": tensor_digest(buffers.items()),
            "csfi_generator": tensor_digest([("g", pl_module.csfi_generator.get_state())]),
        }
        ranks = gather_objects(mine)
        self.report = {
            "world_size": len(ranks),
            "params_identical": len({r["params"] for r in ranks}) == 1,
            # buffers that differ between ranks: BatchNorm running statistics, updated by each rank
            # on its own batches (DDP reduces gradients only; rank 0's are exported, every rank's
            # are checkpointed)
            "rank_local_buffers": sorted(k for k in buffers if len({d[k] for d in per_buffer}) > 1),
            "csfi_generators_distinct": len({r["csfi_generator"] for r in ranks}) == len(ranks),
            "ranks": ranks,
        }
