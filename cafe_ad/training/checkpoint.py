"""Checkpoints: one per epoch plus ``last.ckpt``, exact resume, and the final ``model.pt``.

Lightning saves the weights, both optimisers, the LR scheduler, the epoch and the global step.
For an exact continuation ``PlannerModule`` adds (``on_save_checkpoint``) what Lightning leaves
out: the RNG states (torch CPU / CUDA, numpy, python ``random``), its CSFI generator and the pi_o
step counter. The data order needs nothing: epoch e always reads in (seed, e) order and the
augmentation draws per (seed, e, token).

``model.pt`` is written by ``cafe_ad.model.export.export_model``: the state dict and the model,
feature and training configurations, no pickled module (its docstring has the layout).
"""

from __future__ import annotations

import random
from pathlib import Path
from typing import Any

import numpy as np
import torch
from lightning.pytorch.callbacks import ModelCheckpoint

LAST = "last"
EPOCH_TEMPLATE = "epoch-{epoch:03d}"
CKPT_SUFFIX = ".ckpt"


def epoch_checkpoints(directory: Path) -> ModelCheckpoint:
    """A checkpoint after every epoch (all kept) and ``last.ckpt``."""
    return ModelCheckpoint(
        dirpath=str(directory), filename=EPOCH_TEMPLATE, save_top_k=-1, every_n_epochs=1, save_last=True,
        auto_insert_metric_name=False, save_on_train_epoch_end=True, enable_version_counter=False,
    )  # fmt: skip


def last_checkpoint(directory: Path) -> Path | None:
    """``last.ckpt`` of a run folder, if a previous run left one."""
    path = Path(directory) / f"{LAST}{CKPT_SUFFIX}"
    return path if path.exists() else None


def capture_rng_state() -> dict[str, Any]:
    """Every global RNG a training step draws from."""
    state = {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()}
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def restore_rng_state(state: dict[str, Any]) -> None:
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])
