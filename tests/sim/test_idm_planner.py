"""The devkit IDM planner: the IDM law, the BFS route plan, and closed-loop stops."""

from __future__ import annotations

import numpy as np
import pytest

from cafe_ad.nuplan.vehicle import PACIFICA
from cafe_ad.sim.config import load_sim_config
from cafe_ad.sim.planners import planner_factory
from cafe_ad.sim.planners.idm import IdmPlanner
from cafe_ad.sim.planners.route import RouteLanes, bfs_route_plan, start_lane_devkit
from tests.sim.planner_world import ROUTE, closed_loop, ego_at, objects, planner_cfg, world_api
from tests.support.feature_world import OX, OY, PARAMS


@pytest.fixture(scope="module")
def api():
    return world_api()


def test_bfs_route_plan_reaches_last_roadblock(api):
    route = RouteLanes.build(api, ROUTE + ("999",))  # an id outside the map is skipped
    assert route.roadblock_ids == ROUTE
    lane, block = start_lane_devkit(api, route, np.array([OX + 20.0, OY + 1.75]))
    assert (lane, block) == ("1", 0)
    path, found = bfs_route_plan(api, route, lane, block)
    assert found and path == ["1", "10", "3"]
    path, found = bfs_route_plan(api, RouteLanes.build(api, ("100", "300")), "2", 0)
    assert found and path == ["2", "11"]


def test_idm_stops_behind_stopped_lead(api):
    planner = IdmPlanner(planner_cfg().idm)
    lead_x = 60.0
    states = closed_loop(planner, api, ego_at(20.0, 8.0), lambda t: objects([lead_x]), red=False, steps=120)
    front = states.x[-1] - OX + PACIFICA.front_length
    assert states.vx[-1] < 0.3
    assert lead_x - 2.25 - front > 0.0  # never touched the lead's rear bumper
    assert lead_x - 2.25 - front < 4.0  # and stopped close behind it (s0 = 1 m)


def test_idm_stops_at_red_light_and_goes_on_green(api):
    red_states = closed_loop(
        IdmPlanner(planner_cfg().idm), api, ego_at(70.0, 6.0), lambda t: objects([]), red=True, steps=100
    )
    front = red_states.x - OX + PACIFICA.front_length
    assert red_states.vx[-1] < 0.3 and front.max() <= 100.0 + 0.1  # connector 10 starts at x = 100
    green = closed_loop(
        IdmPlanner(planner_cfg().idm), api, ego_at(70.0, 6.0), lambda t: objects([]), red=False, steps=100
    )
    assert green.x[-1] - OX > 110.0


def test_idm_deterministic_and_registered(api):
    make = planner_factory("idm", planner_cfg(), load_sim_config(PARAMS))
    a = closed_loop(make(None), api, ego_at(20.0, 8.0), lambda t: objects([60.0]), red=False, steps=20)
    b = closed_loop(make(None), api, ego_at(20.0, 8.0), lambda t: objects([60.0]), red=False, steps=20)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.vx, b.vx)
    with pytest.raises(KeyError, match="unknown planner"):
        planner_factory("nope", planner_cfg(), None)
