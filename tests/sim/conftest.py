"""Fixtures of the simulator tests: the world's map root (session) and configs."""

from __future__ import annotations

import pytest

from cafe_ad.nuplan.map_io import load_map
from cafe_ad.nuplan.scenario import load_scenario_config
from cafe_ad.sim.config import load_sim_config
from tests.sim import world
from tests.support.feature_world import PARAMS


@pytest.fixture(scope="session")
def sim_cfg():
    return load_sim_config(PARAMS)


@pytest.fixture(scope="session")
def scenario_cfg():
    return load_scenario_config(PARAMS)


@pytest.fixture(scope="session")
def maps_root(tmp_path_factory):
    return world.write_root(tmp_path_factory.mktemp("maps"))


@pytest.fixture(scope="session")
def map_api(maps_root):
    return load_map(maps_root, world.MAP_NAME)
