"""One local Ray per test module that needs it (starting Ray costs seconds, not each test)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from cafe_ad.execution import load_executor_config
from cafe_ad.execution.config import ExecutorConfig


@pytest.fixture(scope="module")
def ray_session():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, logging_level="WARNING")
    yield ray
    ray.shutdown()


@pytest.fixture
def local_cfg() -> ExecutorConfig:
    """The params.yaml executor with kind local (its own retries and share, whatever they are)."""
    return replace(load_executor_config(), kind="local")


@pytest.fixture
def ray_cfg(ray_session) -> ExecutorConfig:
    return replace(load_executor_config(), kind="ray")
