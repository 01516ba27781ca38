"""The model's horizons follow the features': ``model.history_frames`` / ``future_steps`` are the
``cache:`` section's frames, never restated in ``model:``."""

from __future__ import annotations

import pytest
import yaml

from cafe_ad.config import ParamsError, load_section
from cafe_ad.features.config import FeatureConfig
from cafe_ad.model.config import load_model_config
from tests.model.conftest import PARAMS


def _params(tmp_path, cache=None, model=None):
    doc = yaml.safe_load(PARAMS.read_text())
    doc["cache"].update(cache or {})
    doc["model"].update(model or {})
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize(("history_s", "future_s"), [(2.0, 8.0), (1.0, 6.0)])
def test_horizons_are_the_cache_s_frames(tmp_path, history_s, future_s):
    path = _params(tmp_path, cache={"history_s": history_s, "future_s": future_s})
    feat, cfg = load_section(FeatureConfig, "cache", path), load_model_config(path)
    assert cfg.history_frames == feat.history_steps + 1  # the current frame is a history frame of the model
    assert cfg.future_steps == feat.future_steps
    assert feat.num_frames == cfg.history_frames + cfg.future_steps


@pytest.mark.parametrize("key", ["history_frames", "future_steps"])
def test_a_restated_horizon_is_refused(tmp_path, key):
    with pytest.raises(ParamsError, match=f"model.{key}"):
        load_model_config(_params(tmp_path, model={key: 21}))
