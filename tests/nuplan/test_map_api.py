"""MapAPI on a hand-built two-roadblock network joined by an intersection."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, box

from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.nuplan.map_layers import Layer, MapData, MapLayer, StopPolygonType, layers_from

W = 3.5  # lane width (m)
X0, X1, X2, X3 = 0.0, 50.0, 60.0, 110.0  # roadblock 100 spans X0..X1, the junction X1..X2, 200 X2..X3
OX, OY = 664_000.0, 3_997_000.0  # Las Vegas UTM offset: queries must work at real magnitudes


def _xy(coords):
    return [(OX + x, OY + y) for x, y in coords]


def _box(x0, y0, x1, y1):
    return box(OX + x0, OY + y0, OX + x1, OY + y1)


def _line(*coords):
    return LineString(_xy(coords))


def build_network(dangling: bool = False) -> MapData:
    """Lanes 1 (left, y 3.5..7) and 2 (right, y 0..3.5) in group 100, lanes 3, 4 in group 200.

    Connectors 10: 1->3 (traffic light, stop line 500), 11: 2->4, 12: 2->3, all in lane group
    connector 300 inside intersection 400. ``dangling`` adds connector 13 whose exit lane 99
    does not exist (and which has no baseline path).
    """
    lanes = MapLayer.build(
        Layer.LANES,
        [1, 2, 3, 4],
        [_box(X0, W, X1, 2 * W), _box(X0, 0, X1, W), _box(X2, W, X3, 2 * W), _box(X2, 0, X3, W)],
        lane_fid=[1, 2, 3, 4],
        lane_group_fid=[100, 100, 200, 200],
        lane_index=[0, 1, 0, 1],
        left_boundary_fid=[1002, 1001, 1005, 1004],
        right_boundary_fid=[1001, 1000, 1004, 1003],
        speed_limit_mps=[15.0, None, 15.0, 15.0],
    )
    conn_ends = {
        10: ((X1, 1.5 * W), (X2, 1.5 * W)),
        11: ((X1, 0.5 * W), (X2, 0.5 * W)),
        12: ((X1, 0.5 * W), (X2, 1.5 * W)),
    }
    conn_fids = [10, 11, 12] + ([13] if dangling else [])
    if dangling:
        conn_ends[13] = ((X1, 0.5 * W), (X2, 0.5 * W))
    connectors = MapLayer.build(
        Layer.LANE_CONNECTORS,
        conn_fids,
        [_line(*conn_ends[f]) for f in conn_fids],
        exit_lane_fid=[1, 2, 2] + ([99] if dangling else []),
        entry_lane_fid=[3, 4, 3] + ([4] if dangling else []),
        lane_group_connector_fid=[300] * len(conn_fids),
        speed_limit_mps=[10.0, 10.0, None] + ([None] if dangling else []),
        traffic_light_stop_line_fids=["500", None, ""] + ([None] if dangling else []),
        intersection_fid=[400] * len(conn_fids),
    )
    lc_polys = MapLayer.build(
        Layer.LANE_CONNECTOR_POLYGONS,
        [20, 21, 22] + ([23] if dangling else []),
        [_line(*conn_ends[f]).buffer(W / 2, cap_style="flat") for f in conn_fids],
        lane_connector_fid=conn_fids,
        left_boundary_fid=[1006] * len(conn_fids),
        right_boundary_fid=[1006] * len(conn_fids),
    )
    paths = {
        1: ((X0, 1.5 * W), (X1, 1.5 * W)),
        2: ((X0, 0.5 * W), (X1, 0.5 * W)),
        3: ((X2, 1.5 * W), (X3, 1.5 * W)),
        4: ((X2, 0.5 * W), (X3, 0.5 * W)),
    }
    baselines = MapLayer.build(
        Layer.BASELINE_PATHS,
        [31, 32, 33, 34, 40, 41, 42],
        [_line(*paths[f]) for f in (1, 2, 3, 4)] + [_line(*conn_ends[f]) for f in (10, 11, 12)],
        lane_fid=[1, 2, 3, 4, None, None, None],
        lane_connector_fid=[None, None, None, None, 10, 11, 12],
    )
    bounds = MapLayer.build(
        Layer.BOUNDARIES,
        [1000, 1001, 1002, 1003, 1004, 1005, 1006],
        [_line((X0, y), (X1, y)) for y in (0, W, 2 * W)]
        + [_line((X2, y), (X3, y)) for y in (0, W, 2 * W)]
        + [_line((X1, 0), (X2, 0))],
        boundary_type_fid=[0] * 7,
    )
    groups = MapLayer.build(Layer.LANE_GROUPS, [100, 200], [_box(X0, 0, X1, 2 * W), _box(X2, 0, X3, 2 * W)])
    lgc = MapLayer.build(
        Layer.LANE_GROUP_CONNECTORS,
        [300],
        [_box(X1, 0, X2, 2 * W)],
        from_lane_group_fid=[100],
        to_lane_group_fid=[200],
        intersection_fid=[400],
    )
    layers = layers_from(
        lanes,
        connectors,
        lc_polys,
        baselines,
        bounds,
        groups,
        lgc,
        MapLayer.build(Layer.INTERSECTIONS, [400], [_box(X1, 0, X2, 2 * W)], intersection_type_fid=[1]),
        MapLayer.build(
            Layer.STOP_POLYGONS,
            [500],
            [_box(X1 - 1, W, X1, 2 * W)],
            stop_polygon_type_fid=[int(StopPolygonType.TRAFFIC_LIGHT)],
        ),
        MapLayer.build(Layer.CROSSWALKS, [600], [_box(70, 0, 72, 2 * W)]),
        MapLayer.build(Layer.WALKWAYS, [700], [_box(X0, -4, X3, -1)]),
        MapLayer.build(Layer.ROAD_SEGMENTS, [800, 801], [_box(X0, 0, X1, 2 * W), _box(X2, 0, X3, 2 * W)]),
        MapLayer.build(Layer.CARPARK_AREAS, [900], [_box(0, 20, 10, 30)]),
        MapLayer.build(Layer.PUDO, [950], [_box(20, -1, 25, 0)]),
    )
    return MapData("us-nv-las-vegas-strip", "9.15.1915", 32611, dict(layers))


@pytest.fixture(scope="module")
def api() -> MapAPI:
    return MapAPI(build_network())


def _random_points(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([OX + rng.uniform(-10, 120, n), OY + rng.uniform(-10, 35, n)])


def test_successors_predecessors(api):
    assert api.successors("1") == ("10",)
    assert api.successors("2") == ("11", "12")
    assert api.predecessors("3") == ("10", "12")
    assert api.predecessors("1") == ()
    assert api.successors("10") == ("3",) and api.predecessors("10") == ("1",)
    assert api.lane_connector("12").successors == ("3",)


def test_neighbours_and_roadblocks(api):
    assert api.neighbors("1") == (None, "2")
    assert api.neighbors("2") == ("1", None)
    assert api.neighbors("4") == ("3", None)
    rb = api.roadblock("100")
    assert rb.interior_ids == ("1", "2") and rb.outgoing == ("300",) and rb.incoming == ()
    assert api.roadblock("200").incoming == ("300",)
    rbc = api.roadblock_connector("300")
    assert rbc.interior_ids == ("10", "11", "12")
    assert (rbc.incoming, rbc.outgoing, rbc.intersection_id) == (("100",), ("200",), "400")
    assert api.lane("3").roadblock_id == "200" and api.lane_connector("11").roadblock_id == "300"


def test_lane_attributes(api):
    lane = api.lane("1")
    assert lane.speed_limit_mps == 15.0 and api.speed_limit("2") is None
    assert api.speed_limit("12") is None and api.speed_limit("10") == 10.0
    np.testing.assert_array_equal(lane.centerline, np.array(_xy([(X0, 1.5 * W), (X1, 1.5 * W)])))
    np.testing.assert_array_equal(lane.left_boundary[:, 1], OY + 2 * W)
    np.testing.assert_array_equal(lane.right_boundary[:, 1], OY + W)
    conn = api.lane_connector("10")
    assert conn.is_connector and conn.intersection_id == "400" and conn.polygon is not None
    assert api.has_traffic_lights("10") and not api.has_traffic_lights("11")
    assert not api.has_traffic_lights("12")  # empty string = no stop lines
    (stop,) = api.traffic_light_stop_lines("10")
    assert stop.id == "500" and stop.type is StopPolygonType.TRAFFIC_LIGHT


def test_nearest_lane(api):
    lane, dist, is_conn = api.nearest_lane(OX + 25, OY + 5)
    assert (lane, dist, is_conn) == ("1", 0.0, False)
    lane, dist, _ = api.nearest_lane(OX + 25, OY - 2)
    assert lane == "2" and dist == pytest.approx(2.0)
    assert api.nearest_lane(OX + 55, OY + 0.5 * W)[2]  # inside the junction: a connector


def test_nearest_lanes_matches_brute_force(api):
    pts = _random_points(300, seed=0)
    res = api.nearest_lanes(pts)
    ids = api.lane_ids + api.lane_connector_ids
    polys = np.array([api.lane_or_connector(i).polygon for i in ids], dtype=object)
    d = shapely.distance(shapely.points(pts)[:, None], polys[None, :])
    np.testing.assert_allclose(res.distance, d.min(axis=1), atol=1e-9)
    chosen = np.array([ids.index(i) for i in res.ids])
    np.testing.assert_allclose(d[np.arange(len(pts)), chosen], d.min(axis=1), atol=1e-9)


def test_point_in_lane_or_connector(api):
    pts = _random_points(400, seed=1)
    ids = api.lane_ids + api.lane_connector_ids
    polys = np.array([api.lane_or_connector(i).polygon for i in ids], dtype=object)
    expected = shapely.intersects(shapely.points(pts)[:, None], polys[None, :]).any(axis=1)
    np.testing.assert_array_equal(api.is_in_lane_or_connector(pts), expected)
    assert expected.any() and not expected.all()
    assert api.lanes_at(OX + 25, OY + 1) == ("2",)
    assert set(api.lanes_at(OX + 55, OY + 0.5 * W)) == {"11", "12"}
    assert api.lanes_at(OX + 25, OY + 50) == ()


def test_objects_within(api):
    found = api.objects_within(
        OX + 71, OY + 3, 2.0, [Layer.CROSSWALKS, Layer.LANES, Layer.STOP_POLYGONS, Layer.WALKWAYS]
    )
    assert found[Layer.CROSSWALKS] == ("600",)
    assert found[Layer.LANES] == ("3", "4")
    assert found[Layer.STOP_POLYGONS] == () and found[Layer.WALKWAYS] == ()
    near_stop = api.objects_within(OX + X1 + 0.5, OY + W + 1, 1.0, [Layer.STOP_POLYGONS, Layer.LANE_CONNECTORS])
    assert near_stop[Layer.STOP_POLYGONS] == ("500",)
    assert set(near_stop[Layer.LANE_CONNECTORS]) == {"10", "11", "12"}


def test_drivable_area(api):
    pts = _random_points(400, seed=2)
    drivable = shapely.union_all([_box(X0, 0, X3, 2 * W), _box(0, 20, 10, 30)])
    np.testing.assert_array_equal(api.in_drivable_area(pts), shapely.intersects(drivable, shapely.points(pts)))
    np.testing.assert_allclose(api.distance_to_drivable(pts), shapely.distance(drivable, shapely.points(pts)))
    assert api.distance_to_drivable(np.array([[OX + 55, OY + 10]]))[0] == pytest.approx(3.0)
    assert api.drivable_area.area == pytest.approx(drivable.area)
    assert api.polygons(Layer.PUDO).ids.tolist() == ["950"]
    assert api.crosswalks().ids.tolist() == ["600"] and api.intersections().ids.tolist() == ["400"]


def test_check_graph_clean_and_dangling():
    assert MapAPI(build_network()).check_graph() == []
    problems = MapAPI(build_network(dangling=True)).check_graph()
    assert "lane connector 13: exit lane 99 does not exist" in problems
    assert "lane connector 13: has 0 baseline paths, expected 1" in problems
    assert len(problems) == 2


def test_check_graph_missing_group_and_extra_baseline():
    data = build_network()
    data.layers[Layer.LANE_GROUPS.value] = data.layers[Layer.LANE_GROUPS.value].take(np.array([0]))
    bp = data.layers[Layer.BASELINE_PATHS.value]
    dup = MapLayer.build(
        Layer.BASELINE_PATHS,
        np.append(bp.fid, 99),
        np.append(bp.geometry, bp.geometry[0]),
        lane_fid=np.append(bp.columns["lane_fid"], 1.0),
        lane_connector_fid=np.append(bp.columns["lane_connector_fid"], np.nan),
    )
    data.layers[Layer.BASELINE_PATHS.value] = dup
    data.layers[Layer.LANE_CONNECTORS.value].columns["traffic_light_stop_line_fids"][1] = "500, 777"
    problems = MapAPI(data).check_graph()
    assert "lane 3: lane group 200 does not exist" in problems
    assert "lane group connector 300: lane group 200 does not exist" in problems
    assert "lane 1: has 2 baseline paths, expected 1" in problems
    assert "lane connector 11: stop line 777 does not exist" in problems
    assert "lane 4: lane group 200 does not exist" in problems and len(problems) == 5
