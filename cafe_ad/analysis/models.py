"""Trained checkpoints of a variant: discovery under ``<train_dir>/<variant>/`` and loading.

Discovery is by file name, so it works with any checkpoint writer: every ``*.pt`` / ``*.ckpt`` /
``*.pth`` file below the variant folder is a checkpoint; a name carrying ``epoch=N`` (or
``epoch_N``, ``epoch-N``) is the checkpoint of epoch N, the others are candidates for the final
model (``model.*`` first, then ``final.*``, ``last.*``, then by name). Without one, the highest epoch is the final model.

Loading: a pickled ``CafeModel`` (or a dict with a 'model' entry, the format the learned planner
reads, ``cafe_ad.sim.planners.learned.resolve_model``) is used as is; any other checkpoint goes
through ``cafe_ad.training.inference.load_planner``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

CHECKPOINT_SUFFIXES = (".pt", ".ckpt", ".pth")
FINAL_STEMS = ("model", "final", "last")  # preferred names of the final model, in this order
EPOCH_PATTERN = re.compile(r"epoch[=_-]?(\d+)")


@dataclass(frozen=True)
class CheckpointSet:
    """The checkpoints of one variant.

    Attributes:
        variant: the variant name. final: the trained model (None when nothing was found).
        epochs: (epoch, path) sorted by epoch.
    """

    variant: str
    final: Optional[Path]
    epochs: tuple[tuple[int, Path], ...]


def find_checkpoints(train_dir: Path, variant: str) -> CheckpointSet:
    """The checkpoints below ``train_dir/variant`` (an empty set when the folder is missing)."""
    root = Path(train_dir) / variant
    files = sorted(p for p in root.rglob("*") if p.is_file() and p.suffix in CHECKPOINT_SUFFIXES) \
        if root.is_dir() else []
    epochs, others = [], []
    for p in files:
        m = EPOCH_PATTERN.search(p.stem)
        (epochs.append((int(m.group(1)), p)) if m else others.append(p))
    epochs.sort(key=lambda e: (e[0], str(e[1])))
    others.sort(key=lambda p: (FINAL_STEMS.index(p.stem) if p.stem in FINAL_STEMS else len(FINAL_STEMS), str(p)))
    final = others[0] if others else (epochs[-1][1] if epochs else None)
    return CheckpointSet(variant, final, tuple(epochs))


def _as_model(obj: Any) -> Any:
    """The ``CafeModel`` inside whatever a loader returned (a model, a planner or a dict)."""
    from torch import nn

    if isinstance(obj, dict) and "model" in obj:
        obj = obj["model"]
    if not isinstance(obj, nn.Module) and isinstance(getattr(obj, "model", None), nn.Module):
        obj = obj.model
    if not isinstance(obj, nn.Module) or not hasattr(obj, "variant"):
        raise ValueError(f"not a CafeModel checkpoint: got {type(obj).__name__}")
    return obj


def load_model(path: Path, device: str) -> Any:
    """The ``CafeModel`` of a checkpoint, in eval mode on ``device``.

    A pickled model (or {'model': model}) is used directly; anything else (e.g. a Lightning
    checkpoint of weights) goes through the training package's ``load_planner``.
    """
    import torch

    obj = torch.load(Path(path), map_location=device, weights_only=False)
    try:
        model = _as_model(obj)
    except ValueError:
        try:
            from cafe_ad.training.inference import load_planner
        except ImportError:
            raise ValueError(f"{path}: not a pickled CafeModel, and cafe_ad.training.inference is not "
                             "available to read it") from None
        model, _cfg = load_planner(Path(path), device)
        model = _as_model(model)
    return model.to(device).eval()
