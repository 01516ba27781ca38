"""Trained checkpoints of a variant: discovery under ``<train_dir>/<variant>/`` and loading.

Discovery is by file name, so it works with any checkpoint writer: every ``*.pt`` / ``*.ckpt`` /
``*.pth`` file below the variant folder is a checkpoint; a name carrying ``epoch=N`` (or
``epoch_N``, ``epoch-N``) is the checkpoint of epoch N, the others are candidates for the final
model (``model.*`` first, then ``final.*``, ``last.*``, then by name). Without one, the highest epoch is the final model.

Loading: an exported model (``cafe_ad.model.export``: state dict and configurations, the format
the learned planner reads) or a Lightning checkpoint (``cafe_ad.training.inference.load_planner``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

from cafe_ad.features.config import FeatureConfig, feature_differences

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
    files = (
        sorted(p for p in root.rglob("*") if p.is_file() and p.suffix in CHECKPOINT_SUFFIXES) if root.is_dir() else []
    )
    epochs, others = [], []
    for p in files:
        m = EPOCH_PATTERN.search(p.stem)
        (epochs.append((int(m.group(1)), p)) if m else others.append(p))
    epochs.sort(key=lambda e: (e[0], str(e[1])))
    others.sort(key=lambda p: (FINAL_STEMS.index(p.stem) if p.stem in FINAL_STEMS else len(FINAL_STEMS), str(p)))
    final = others[0] if others else (epochs[-1][1] if epochs else None)
    return CheckpointSet(variant, final, tuple(epochs))


def load_model(path: Path, device: str, cache_features: Optional[FeatureConfig] = None) -> Any:
    """The ``CafeModel`` of a checkpoint, in eval mode on ``device``: an exported ``model.pt``
    (``cafe_ad.model.export``, whatever the file's suffix) or a Lightning checkpoint of the train
    stage (``cafe_ad.training.inference.load_planner``).

    An exported model carries the features it was trained on: with ``cache_features`` (what the
    analysed samples were built with) given, a model whose features differ is refused
    (ValueError naming the fields), since its outputs on those samples would mean nothing."""
    import torch

    from cafe_ad.model.export import FORMAT, load_exported

    obj = torch.load(Path(path), map_location="cpu", weights_only=False)
    if isinstance(obj, dict) and obj.get("format") == FORMAT:
        exported = load_exported(Path(path), device)
        diff = feature_differences(exported.feature_config, cache_features) if cache_features is not None else []
        if diff:
            raise ValueError(f"{path}: trained on features other than the cache's (cache: {', '.join(diff)} differ)")
        return exported.model
    try:
        from cafe_ad.training.inference import load_planner
    except ImportError:
        raise ValueError(
            f"{path}: not an exported model, and cafe_ad.training.inference is not available to read it"
        ) from None
    model, _cfg = load_planner(Path(path), device)
    return model.to(device).eval()
