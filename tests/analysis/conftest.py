"""Fixtures of the analysis tests: an untrained CAFE model of the params.yaml sizes."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from cafe_ad.model.config import load_model_config
from cafe_ad.model.planner_model import CafeModel
from cafe_ad.model.variants import CAFE

PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"


@pytest.fixture(scope="session")
def cfg_model():
    cfg = load_model_config(PARAMS)
    torch.manual_seed(0)
    return CafeModel(cfg, 4, CAFE).eval(), cfg
