"""Fixtures of the training tests (their helpers are in tests/support/training.py)."""

from __future__ import annotations

import pytest
import torch

from cafe_ad.model.config import ModelConfig
from tests.support.training import fast_model_config


@pytest.fixture()
def fast_cfg() -> ModelConfig:
    return fast_model_config()


@pytest.fixture(autouse=True, scope="session")
def _one_thread():
    """Two torch threads on two shared cores thrash; tests are faster on one."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
