"""The train stage's exported model (``model.pt``): weights plus the configurations they need.

``model.pt`` holds no pickled module, so it survives a refactor of the model's classes:

    {"format": FORMAT, "state_dict": {...}, "model_config": {...}, "feature_config": {...},
     "train_config": {...}, "variant": str, "type_names": [...]}

``feature_config`` is the ``cache:`` section the model was trained on: whoever runs the model
(the closed-loop planners, the analyses) builds its inputs from it, never from the working
directory's params.yaml. Loading is strict: a file without one of these entries, or whose
configuration no longer matches the dataclasses, is refused with an error naming the file.
"""

from __future__ import annotations

import dataclasses
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from cafe_ad.config import ParamsError, from_mapping
from cafe_ad.features.config import FeatureConfig
from cafe_ad.io import atomic_path
from cafe_ad.model.config import ModelConfig
from cafe_ad.model.planner_model import CafeModel
from cafe_ad.model.variants import get_variant

FORMAT = 2  # 1: the pickled module of earlier builds (refused: retrain)
ENTRIES = ("format", "state_dict", "model_config", "feature_config", "train_config", "variant", "type_names")


class ExportError(ValueError):
    """A file is not a usable exported model; the message names it."""


@dataclass(frozen=True)
class ExportedModel:
    """A loaded ``model.pt``.

    Attributes:
        model: the CafeModel, in eval mode on the requested device.
        model_config / feature_config: the configurations it was built and trained with.
        variant: pluto / apt / csfi / cafe. type_names: scenario type names by id.
    """

    model: CafeModel
    model_config: ModelConfig
    feature_config: FeatureConfig
    variant: str
    type_names: tuple[str, ...]


def export_model(
    path: Path,
    model: torch.nn.Module,
    model_config: ModelConfig,
    feature_config: FeatureConfig,
    train_config: Any,
    variant: str,
    type_names: list[str],
) -> None:
    """Write the final weights and configurations atomically (see the module docstring)."""
    state = {k: v.detach().to("cpu") for k, v in model.state_dict().items()}
    payload = {
        "format": FORMAT,
        "state_dict": state,
        "model_config": dataclasses.asdict(model_config),
        "feature_config": dataclasses.asdict(feature_config),
        "train_config": dataclasses.asdict(train_config),
        "variant": variant,
        "type_names": list(type_names),
    }
    # through a file handle: torch names the archive's folder after a path it is given (here
    # the temporary name), and the same weights would give other bytes (another dvc.lock hash)
    with atomic_path(Path(path)) as tmp, open(tmp, "wb") as fh:
        torch.save(payload, fh)


def read_payload(path: Path) -> dict:
    """The checked entries of a ``model.pt`` (tensors on the CPU)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such exported model")
    try:
        obj = torch.load(path, map_location="cpu", weights_only=True)  # plain data only: no pickled classes
    except pickle.UnpicklingError:
        raise ExportError(
            f"{path}: holds pickled objects, not a model.pt of format {FORMAT}; retrain the variant"
        ) from None
    if not isinstance(obj, dict) or obj.get("format") != FORMAT:
        found = obj.get("format") if isinstance(obj, dict) else type(obj).__name__
        raise ExportError(f"{path}: not a model.pt of format {FORMAT} (found {found!r}); retrain the variant")
    missing = [k for k in ENTRIES if k not in obj]
    if missing:
        raise ExportError(f"{path}: missing entries {missing}")
    return obj


def load_exported(path: Path, device: str | torch.device = "cpu") -> ExportedModel:
    """The model of a ``model.pt`` with its configurations, in eval mode on ``device``."""
    obj = read_payload(path)
    try:
        mcfg = from_mapping(ModelConfig, obj["model_config"], source=str(path), prefix="model_config.")
        fcfg = from_mapping(FeatureConfig, obj["feature_config"], source=str(path), prefix="feature_config.")
    except ParamsError as err:
        raise ExportError(f"{err} (the model was exported by another version of the code; retrain it)") from None
    names = tuple(obj["type_names"])
    model = CafeModel(mcfg, len(names), get_variant(obj["variant"]))
    model.load_state_dict(obj["state_dict"])
    return ExportedModel(model.to(device).eval(), mcfg, fcfg, str(obj["variant"]), names)
