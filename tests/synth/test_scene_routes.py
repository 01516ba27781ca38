"""Scene routes of at least two roadblocks (the devkit IDM planner asserts it)."""

from __future__ import annotations

import numpy as np

from cafe_ad.synth.roadnet import Control
from cafe_ad.synth.scene_routes import MIN_ROUTE_ROADBLOCKS, extend_route
from cafe_ad.synth.traffic.lanegeom import LaneTable
from tests.synth._toynet import toy_network


def _table():
    # lane 1 (roadblock 10) -> connector 3 (roadblock 30) -> lane 2 (roadblock 20), a dead end
    return LaneTable.from_network(toy_network(Control.STOP_SIGN))


def test_a_route_of_two_roadblocks_is_kept():
    assert extend_route((10, 30), 3, np.array([1, 3, 2]), _table()) == (10, 30)


def test_one_roadblock_is_extended_along_the_planned_lanes():
    # the ego waits on lane 1; its plan goes on through connector 3
    assert extend_route((10,), 1, np.array([1, 3, 2]), _table()) == (10, 30)


def test_past_the_plan_the_map_successors_extend_it():
    assert extend_route((10,), 1, np.array([1]), _table()) == (10, 30)
    assert MIN_ROUTE_ROADBLOCKS == 2


def test_a_dead_end_cannot_be_extended():
    assert extend_route((20,), 2, np.array([2]), _table()) == (20,)
    assert extend_route((), None, np.array([], np.int64), _table()) == ()
