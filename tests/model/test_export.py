"""The exported model: weights and configurations, no pickled module; it loads into a fresh
model with identical outputs and refuses what it cannot rebuild."""

from __future__ import annotations

import zipfile

import pytest
import torch

from cafe_ad.config import load_section
from cafe_ad.features.config import FeatureConfig
from cafe_ad.model.export import ExportError, export_model, load_exported
from cafe_ad.model.planner_model import CafeModel
from cafe_ad.model.variants import VARIANTS, get_variant
from cafe_ad.training.config import load_train_config
from tests.model.conftest import PARAMS
from tests.model.fake_batch import make_batch

TYPES = ["a", "b", "c", "d", "e"]


def _export(path, cfg, name: str, seed: int = 3) -> CafeModel:
    torch.manual_seed(seed)
    model = CafeModel(cfg, len(TYPES), get_variant(name)).eval()
    export_model(path, model, cfg, load_section(FeatureConfig, "cache", PARAMS), load_train_config(PARAMS), name, TYPES)
    return model


@pytest.mark.parametrize("name", list(VARIANTS))
def test_save_load_into_a_fresh_model_gives_identical_outputs(tmp_path, cfg, name):
    saved = _export(tmp_path / "model.pt", cfg, name)
    loaded = load_exported(tmp_path / "model.pt")
    assert loaded.model is not saved and loaded.variant == name and loaded.type_names == tuple(TYPES)
    assert loaded.model_config == cfg
    assert loaded.feature_config == load_section(FeatureConfig, "cache", PARAMS)
    batch = make_batch(3, 7, 10, 2, 3)
    with torch.no_grad():
        a, b = saved(batch, prune=saved.variant.apt), loaded.model(batch, prune=loaded.model.variant.apt)
    for field in ("trajectory", "logits", "agent_prediction", "ref_free", "hidden"):
        assert torch.equal(getattr(a, field), getattr(b, field)), field


def test_the_file_holds_no_pickled_class(tmp_path, cfg):
    _export(tmp_path / "model.pt", cfg, "cafe")
    with zipfile.ZipFile(tmp_path / "model.pt") as z:
        (name,) = [n for n in z.namelist() if n.endswith("data.pkl")]
        raw = z.read(name)
    assert b"cafe_ad" not in raw  # no reference to a class of this package: a refactor cannot break it
    torch.load(tmp_path / "model.pt", weights_only=True)  # plain data, loadable without trusting code


def test_a_pickled_module_or_a_stale_configuration_is_refused(tmp_path, cfg):
    torch.save({"model": CafeModel(cfg, len(TYPES), get_variant("pluto"))}, tmp_path / "old.pt")
    with pytest.raises(ExportError, match="old.pt"):
        load_exported(tmp_path / "old.pt")
    _export(tmp_path / "model.pt", cfg, "pluto")
    payload = torch.load(tmp_path / "model.pt", weights_only=True)
    payload["feature_config"] = {**payload["feature_config"], "no_such_key": 1}
    torch.save(payload, tmp_path / "stale.pt")
    with pytest.raises(ExportError, match="stale.pt.*no_such_key"):
        load_exported(tmp_path / "stale.pt")
