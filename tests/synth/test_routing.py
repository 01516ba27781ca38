"""Routing over a synthetic town: random and shortest routes, roadblock ids, crosswalk crossings."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given, settings, strategies as st

from cafe_ad.synth import routing
from cafe_ad.synth.roadnet import Lane, RoadNetwork
from cafe_ad.synth.town import build_town, load_town_config

PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"
_NET = build_town("sg-one-north", seed=4,
                  config=dataclasses.replace(load_town_config(PARAMS), nodes_x=4, nodes_y=3))
_ROAD_LANES = [l.id for l in _NET.lanes.values() if not l.is_connector]


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31), pick=st.integers(0, 10_000), min_len=st.floats(1.0, 3000.0))
def test_random_route_is_connected_and_just_long_enough(seed, pick, min_len):
    start = _ROAD_LANES[pick % len(_ROAD_LANES)]
    path = routing.random_route(_NET, np.random.default_rng(seed), start, min_len)
    assert path[0] == start and routing.is_connected(_NET, path)
    total = routing.route_length(_NET, path)
    assert total >= min_len
    assert total - _NET.lanes[path[-1]].length < min_len or len(path) == 1


def test_random_route_is_deterministic():
    a = routing.random_route(_NET, np.random.default_rng(9), _ROAD_LANES[0], 1500.0)
    b = routing.random_route(_NET, np.random.default_rng(9), _ROAD_LANES[0], 1500.0)
    assert a == b


def test_roadblock_route_follows_the_roadblock_graph():
    path = routing.random_route(_NET, np.random.default_rng(1), _ROAD_LANES[3], 2000.0)
    rbs = routing.roadblock_route(_NET, path)
    assert all(a != b for a, b in zip(rbs[:-1], rbs[1:]))
    assert all(b in _NET.roadblock_successors[a] for a, b in zip(rbs[:-1], rbs[1:]))
    assert rbs == [_NET.lanes[path[0]].roadblock_id] + [
        _NET.lanes[b].roadblock_id for a, b in zip(path[:-1], path[1:])]


def test_shortest_route_beats_a_random_one():
    rnd = routing.random_route(_NET, np.random.default_rng(2), _ROAD_LANES[5], 1200.0)
    best = routing.shortest_route(_NET, rnd[0], rnd[-1])
    assert best[0] == rnd[0] and best[-1] == rnd[-1] and routing.is_connected(_NET, best)
    assert routing.route_length(_NET, best) <= routing.route_length(_NET, rnd) + 1e-9


def test_crosswalk_crossings_are_exact():
    crossing = routing.crosswalk_crossings(_NET)
    assert set(crossing) == {a.id for a in _NET.area_list("crosswalk")}
    for walk in _NET.area_list("crosswalk"):
        hit = {l.id for l in _NET.lanes.values() if walk.polygon.intersects(shapely.LineString(l.centerline))}
        assert set(crossing[walk.id]) == hit and hit


def _one_lane_network() -> RoadNetwork:
    c = np.array([[0.0, 0.0], [10.0, 0.0]])
    lane = Lane(1, False, c, c + [0, 1], c - [0, 1], 10.0, 2, 0, None, None, (), ())
    return RoadNetwork("x", 32611, False, {1: lane}, {2: (1,)}, {2: ()}, {})


def test_random_route_stops_at_a_dead_end():
    with pytest.raises(ValueError, match="no successor"):
        routing.random_route(_one_lane_network(), np.random.default_rng(0), 1, 50.0)
    assert routing.shortest_route(_one_lane_network(), 1, 1) == [1]
