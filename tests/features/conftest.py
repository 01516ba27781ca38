"""Fixtures of the feature tests; the world they draw on is tests/support/feature_world.py."""

from __future__ import annotations

import pytest

from cafe_ad.features.builder import MapContext
from cafe_ad.features.map_features import MapPolylines
from cafe_ad.nuplan.map_api import MapAPI
from tests.support.feature_world import build_map, feature_config, random_sample


@pytest.fixture(scope="session")
def world_map() -> MapContext:
    api = MapAPI(build_map())
    return MapContext(api, MapPolylines.from_map(api, feature_config().points_per_side))


@pytest.fixture(scope="session")
def make_sample():
    """``make_sample(i, agents, map, static, ref, free, seed=, cost_px=, split=)`` -> FeatureSample."""
    return random_sample
