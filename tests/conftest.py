"""Fixtures of every test."""

from __future__ import annotations

import pytest
import torch


@pytest.fixture(autouse=True, scope="session")
def _one_torch_thread():
    """One torch thread per test process: ``make test`` runs two processes on two cores (and the
    end-to-end test's stages beside them), and two threads each oversubscribe the cores (a small
    model's forward and backward ran 8x slower so)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
