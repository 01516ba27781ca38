"""Fixtures of the training tests (their helpers are in tests/support/training.py)."""

from __future__ import annotations

import pytest

from cafe_ad.model.config import ModelConfig
from tests.support.training import fast_model_config


@pytest.fixture()
def fast_cfg() -> ModelConfig:
    return fast_model_config()
