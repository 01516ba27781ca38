"""The analysis refuses a model trained on features other than those of the samples it analyses."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from cafe_ad.analysis.models import load_model
from cafe_ad.config import load_section
from cafe_ad.features.config import FeatureConfig, feature_differences
from tests.analysis.builders import write_checkpoint

PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"


@pytest.fixture(scope="module")
def features() -> FeatureConfig:
    return load_section(FeatureConfig, "cache", PARAMS)


def test_storage_settings_are_no_feature_difference(features):
    moved = dataclasses.replace(features, out_dir="elsewhere", shard_size=3, workers=7, seed=9, splits=("test",))
    assert feature_differences(features, moved) == []
    longer = dataclasses.replace(features, history_s=features.history_s + 1.0, max_agents=features.max_agents + 1)
    assert feature_differences(features, longer) == ["history_s", "max_agents"]
    other_line = dataclasses.replace(
        features, reference_line=dataclasses.replace(features.reference_line, **_bumped(features.reference_line))
    )
    assert feature_differences(features, other_line) == [f"reference_line.{_first_number(features.reference_line)}"]


def test_a_model_of_other_features_is_refused_with_the_fields(tmp_path, features):
    write_checkpoint(tmp_path, "pluto")
    path = tmp_path / "pluto" / "model.pt"
    assert load_model(path, "cpu", features) is not None  # trained on the same features: read
    assert load_model(path, "cpu") is not None  # not checked
    longer = dataclasses.replace(features, history_s=features.history_s + 1.0)
    with pytest.raises(ValueError, match=r"model\.pt: trained on features other than the cache's.*history_s"):
        load_model(path, "cpu", longer)


def _first_number(cfg) -> str:
    return next(f.name for f in dataclasses.fields(cfg) if type(getattr(cfg, f.name)) in (int, float))


def _bumped(cfg) -> dict:
    name = _first_number(cfg)
    return {name: getattr(cfg, name) + 1}
