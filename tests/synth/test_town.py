"""The synthetic towns: lane-graph consistency, traffic side, placement, determinism, areas, and
the nuPlan map layers made from them (checked with the project's map API)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from pyproj import Transformer

from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.nuplan.map_layers import LAYER_SCHEMAS, Layer, StopPolygonType
from cafe_ad.synth.roadnet import Control, Turn
from cafe_ad.synth.town import SITES, build_town, load_town_config
from cafe_ad.synth.town.intersections import lane_pairs
from cafe_ad.synth.town.to_map import network_to_map

PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"
# A small town (4 x 3 junctions) keeps the tests fast; u-turns, car parks and PUDO zones are made
# frequent so each small town has them all; every other knob is the project default.
SMALL = dataclasses.replace(
    load_town_config(PARAMS),
    nodes_x=4,
    nodes_y=3,
    uturn_share=1.0,
    carpark_share=0.5,
    pudo_share=1.0,
    midblock_crosswalk_share=0.4,
)
# (lat, lon) of each real nuPlan city, to check the towns land there.
CITY_LATLON = {
    "us-nv-las-vegas-strip": (36.11, -115.17),
    "us-ma-boston": (42.35, -71.04),
    "us-pa-pittsburgh-hazelwood": (40.41, -79.94),
    "sg-one-north": (1.30, 103.79),
}


@pytest.fixture(scope="module", params=sorted(SITES))
def net(request):
    return build_town(request.param, seed=3, config=SMALL)


def test_connectors_link_existing_lanes(net):
    for lane in net.lanes.values():
        for s in lane.successors:
            assert lane.id in net.lanes[s].predecessors
        for p in lane.predecessors:
            assert lane.id in net.lanes[p].successors
        if lane.is_connector:
            assert len(lane.successors) == 1 and len(lane.predecessors) == 1
            assert not net.lanes[lane.successors[0]].is_connector
            assert not net.lanes[lane.predecessors[0]].is_connector
        else:  # the ring road and car-park turnarounds leave no dead end
            assert lane.successors and lane.predecessors
            assert all(net.lanes[s].is_connector for s in lane.successors)


def test_successor_geometry_is_continuous(net):
    for lane in net.lanes.values():
        for s in lane.successors:
            gap = np.linalg.norm(lane.centerline[-1] - net.lanes[s].centerline[0])
            assert gap < 0.1, (lane.id, s, gap)


def test_neighbours_are_symmetric_and_in_one_roadblock(net):
    for lane in net.lanes.values():
        if lane.left_neighbor is not None:
            left = net.lanes[lane.left_neighbor]
            assert left.right_neighbor == lane.id
            assert left.roadblock_id == lane.roadblock_id and left.lane_index == lane.lane_index - 1
        if lane.right_neighbor is not None:
            assert net.lanes[lane.right_neighbor].left_neighbor == lane.id
    for rb, ids in net.roadblocks.items():
        assert all(net.lanes[i].roadblock_id == rb for i in ids)
        if not net.lanes[ids[0]].is_connector:
            assert sorted(net.lanes[i].lane_index for i in ids) == list(range(len(ids)))


def test_roadblock_graph_matches_lane_graph(net):
    expected: dict[int, set[int]] = {rb: set() for rb in net.roadblocks}
    for lane in net.lanes.values():
        for s in lane.successors:
            expected[lane.roadblock_id].add(net.lanes[s].roadblock_id)
    assert {k: set(v) for k, v in net.roadblock_successors.items()} == expected


def test_lane_ids_are_unique_across_everything(net):
    ids = list(net.lanes) + list(net.roadblocks) + list(net.intersections)
    ids += [a.id for lst in net.areas.values() for a in lst]
    assert len(ids) == len(set(ids))


def test_arterials_have_two_lanes_and_speed_limits_by_class(net):
    sizes = {len(ids) for rb, ids in net.roadblocks.items() if not net.lanes[ids[0]].is_connector}
    assert {SMALL.arterial_lanes, SMALL.local_lanes} <= sizes
    for lane in net.lanes.values():
        if lane.is_connector:
            continue
        rb_size = len(net.roadblocks[lane.roadblock_id])
        if rb_size == SMALL.arterial_lanes and lane.speed_limit_mps != SMALL.driveway_speed_limit_mps:
            assert lane.speed_limit_mps in SMALL.arterial_speed_limits_mps


def test_connector_control_matches_intersection(net):
    stops = {a.id: a for a in net.area_list("stop_line")}
    turns = set()
    for c in (l for l in net.lanes.values() if l.is_connector):
        turns.add(c.turn)
        if c.intersection_id is None:  # a car-park turnaround
            assert c.turn == Turn.UTURN
            continue
        inter = net.intersections[c.intersection_id]
        assert inter.polygon.buffer(0.05).covers(shapely.LineString(c.centerline))
        if inter.control == Control.TRAFFIC_LIGHT:
            assert 0 <= c.signal_group < len(inter.signal.green_s)
            assert stops[c.stop_line_id].stop_type == StopPolygonType.TRAFFIC_LIGHT
        elif inter.control == Control.STOP_SIGN:
            assert c.signal_group is None
            assert stops[c.stop_line_id].stop_type == StopPolygonType.STOP_SIGN
        else:
            assert c.signal_group is None and c.stop_line_id is None
        # the stop line sits at the connector's entry
        assert c.stop_line_id is None or stops[c.stop_line_id].polygon.distance(shapely.Point(c.centerline[0])) < 1e-6
    assert turns == set(Turn)


def test_signal_plans_give_each_group_its_own_green(net):
    plans = [i.signal for i in net.intersections.values() if i.control == Control.TRAFFIC_LIGHT]
    assert plans
    for plan in plans:
        assert len(plan.green_s) >= 2 and SMALL.signal_cycle_s[0] <= plan.cycle_s <= SMALL.signal_cycle_s[1]
        assert plan.yellow_s == SMALL.yellow_s
        t = np.arange(0.0, plan.cycle_s, 0.1)
        green = np.stack([(t - o) % plan.cycle_s < g for o, g in zip(plan.offsets_s, plan.green_s)])
        assert green.sum(axis=0).max() == 1  # never two groups green at once
        assert green.any(axis=1).all()


@pytest.mark.parametrize("location", sorted(SITES))
def test_traffic_side(location):
    """On an east-west road the eastbound lane lies south of the westbound one where traffic keeps
    right (US) and north of it where it keeps left (Singapore)."""
    net = build_town(location, seed=5, config=SMALL)
    lanes = [l for l in net.lanes.values() if not l.is_connector and l.length > 50]
    mid = np.array([l.pose_at(0.5 * l.length) for l in lanes])
    east = np.flatnonzero(np.cos(mid[:, 2]) > 0.9)
    west = np.flatnonzero(np.cos(mid[:, 2]) < -0.9)
    checked = 0
    for i in east:
        d = np.hypot(*(mid[west, :2] - mid[i, :2]).T)
        j = west[np.argmin(d)]
        if d.min() > 4 * SMALL.lane_width_m:
            continue
        east_is_north = mid[i, 1] > mid[j, 1]
        assert east_is_north == SITES[location].left_hand_traffic
        checked += 1
    assert checked >= 4


def test_lane_pairs_mirror_with_traffic_side():
    # 2 -> 2 lanes: a left turn on the right-hand side leaves from the centre lane (index 0)...
    assert lane_pairs(Turn.LEFT, 2, 2, left_hand=False) == [(0, 0)]
    assert lane_pairs(Turn.RIGHT, 2, 2, left_hand=False) == [(1, 1)]
    # ... and on the left-hand side the right turn crosses traffic, from the centre lane (index 1)
    assert lane_pairs(Turn.RIGHT, 2, 2, left_hand=True) == [(1, 1)]
    assert lane_pairs(Turn.LEFT, 2, 1, left_hand=True) == [(0, 0)]
    assert lane_pairs(Turn.STRAIGHT, 2, 2, left_hand=True) == [(1, 1), (0, 0)]


def test_towns_lie_in_their_city(net):
    pts = np.concatenate([l.centerline for l in net.lanes.values()])
    inv = Transformer.from_crs(net.epsg, 4326, always_xy=True)
    lon, lat = inv.transform(pts[:, 0], pts[:, 1])
    clat, clon = CITY_LATLON[net.location]
    assert np.abs(lat - clat).max() < 0.05 and np.abs(lon - clon).max() < 0.05
    assert net.epsg == SITES[net.location].map.epsg


def test_same_seed_same_town_other_seed_other_town():
    a = build_town("us-ma-boston", seed=11, config=SMALL)
    b = build_town("us-ma-boston", seed=11, config=SMALL)
    c = build_town("us-ma-boston", seed=12, config=SMALL)
    assert list(a.lanes) == list(b.lanes)
    for i in a.lanes:
        la, lb = a.lanes[i], b.lanes[i]
        assert np.array_equal(la.centerline, lb.centerline)
        assert np.array_equal(la.left_boundary, lb.left_boundary)
        assert (la.successors, la.signal_group, la.speed_limit_mps) == (
            lb.successors,
            lb.signal_group,
            lb.speed_limit_mps,
        )
    walks = [[x.polygon.wkb for x in n.area_list("crosswalk")] for n in (a, b)]
    assert walks[0] == walks[1]
    first = next(iter(a.lanes))
    assert not np.array_equal(a.lanes[first].centerline, c.lanes[first].centerline)


def test_areas(net):
    for kind in ("crosswalk", "walkway", "carpark", "pudo", "road_segment", "generic_drivable", "stop_line"):
        assert net.area_list(kind), kind
    lanes = [l for l in net.lanes.values() if not l.is_connector]
    lane_polys = {l.id: shapely.Polygon(np.concatenate([l.left_boundary, l.right_boundary[::-1]])) for l in lanes}
    for pudo in net.area_list("pudo"):  # covers (most of) a curb lane
        best = max(lane_polys.values(), key=lambda p: p.intersection(pudo.polygon).area)
        assert best.intersection(pudo.polygon).area > 0.95 * pudo.polygon.area
    for cp in net.area_list("carpark"):  # reached by a driveway with a turnaround inside
        turnarounds = [l for l in net.lanes.values() if l.is_connector and l.intersection_id is None]
        assert any(cp.polygon.contains(shapely.Point(l.centerline[-1])) for l in turnarounds)
    road = shapely.union_all([a.polygon for a in net.area_list("road_segment")])
    for w in net.area_list("walkway"):
        assert w.polygon.intersection(road).area < 1e-6


@settings(max_examples=40, deadline=None)
@given(frac=st.floats(0.05, 0.95), lateral=st.floats(-1.5, 1.5), pick=st.integers(0, 10_000))
def test_projection_recovers_lane_position(frac, lateral, pick):
    net = _vegas()
    lanes = [l for l in net.lanes.values() if not l.is_connector]
    lane = lanes[pick % len(lanes)]
    x, y, h = lane.pose_at(frac * lane.length)
    p = np.array([[x - lateral * np.sin(h), y + lateral * np.cos(h)]])  # `lateral` to the left
    got = net.project(p, max_distance_m=3.0, heading=np.array([h]), max_heading_diff_rad=0.3)
    assert got.valid[0] and got.lane_id[0] == lane.id
    assert abs(got.s[0] - frac * lane.length) < 1e-6 and abs(got.lateral[0] - lateral) < 1e-6


_CACHE: dict = {}


def _vegas():
    if "vegas" not in _CACHE:
        _CACHE["vegas"] = build_town("us-nv-las-vegas-strip", seed=1, config=SMALL)
    return _CACHE["vegas"]


def test_only_movement_uses_every_lane():
    # a corner: the one turn out of a 2-lane road into a 1-lane road merges both lanes
    assert lane_pairs(Turn.LEFT, 2, 1, left_hand=False, only=True) == [(0, 0), (1, 0)]
    assert lane_pairs(Turn.RIGHT, 1, 2, left_hand=True, only=True) == [(0, 1), (0, 0)]


# ---- map layers ------------------------------------------------------------------------------


@pytest.fixture(scope="module", params=["us-pa-pittsburgh-hazelwood", "sg-one-north"])
def town(request):
    net = build_town(request.param, seed=2, config=SMALL)
    return net, network_to_map(net, SITES[request.param].map.version)


def test_every_layer_is_filled(town):
    net, data = town
    assert set(data.layers) == set(LAYER_SCHEMAS)
    for name, layer in data.layers.items():
        assert len(layer) > 0, name
    assert data.epsg == net.epsg


def test_map_graph_is_consistent(town):
    net, data = town
    api = MapAPI(data)
    assert api.check_graph() == []
    for lane in net.lanes.values():
        got = api.lane_or_connector(str(lane.id))
        assert set(api.successors(str(lane.id))) == {str(s) for s in lane.successors}
        assert np.allclose(got.centerline, lane.centerline)
        if not lane.is_connector:
            assert api.neighbors(str(lane.id)) == tuple(
                None if n is None else str(n) for n in (lane.left_neighbor, lane.right_neighbor)
            )


def test_traffic_lights_only_on_signalised_connectors(town):
    net, data = town
    api = MapAPI(data)
    for c in (l for l in net.lanes.values() if l.is_connector):
        inter = net.intersections.get(c.intersection_id)
        lit = inter is not None and inter.control == Control.TRAFFIC_LIGHT
        assert api.has_traffic_lights(str(c.id)) == lit


def test_lanes_lie_in_the_drivable_area(town):
    net, data = town
    api = MapAPI(data)
    pts = np.concatenate([l.centerline for l in net.lanes.values()])
    assert api.in_drivable_area(pts).all()


def test_fids_unique_per_layer_and_lanes_apart_from_connectors(town):
    _, data = town
    for layer in data.layers.values():
        assert len(np.unique(layer.fid)) == len(layer)
    assert not set(data.layer(Layer.LANES).fid) & set(data.layer(Layer.LANE_CONNECTORS).fid)
    assert (data.layer(Layer.LANES).columns["lane_fid"] == data.layer(Layer.LANES).fid).all()
