"""Fixtures of the model tests: the ``small`` model config of params.yaml."""

from __future__ import annotations

from pathlib import Path

import pytest

from cafe_ad.model.config import ModelConfig, load_model_config

PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"


@pytest.fixture(scope="session")
def cfg() -> ModelConfig:
    """The ``small`` model of params.yaml."""
    return load_model_config(PARAMS)
