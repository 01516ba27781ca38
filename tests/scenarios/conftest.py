"""Fixtures of the scenario tests (the log builder is tests/support/scenario_logs.py)."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture
def logs_dir(tmp_path: Path) -> Path:
    d = tmp_path / "root" / "nuplan-v1.1" / "splits" / "mini"
    d.mkdir(parents=True)
    return d
