"""Descriptors on constructed frames with known answers."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely import STRtree

from cafe_ad.nuplan.polygon_index import PolygonIndex
from cafe_ad.nuplan.schema import TrackedObjectType as T
from cafe_ad.scenarios.config import DescriptorConfig
from cafe_ad.scenarios.descriptors import (
    EGO_LENGTH_M,
    EGO_REAR_AXLE_TO_CENTER_M,
    future_displacement,
    future_lateral,
    next_true_index,
    object_descriptors,
    route_descriptors,
)
from cafe_ad.scenarios.route_map import RouteMap, traversal_connectors

CFG = DescriptorConfig(
    radius_m=50.0,
    lead_corridor_half_width_m=1.75,
    lead_max_gap_m=80.0,
    light_lookahead_m=60.0,
    intersection_horizon_m=100.0,
    future_horizon_s=8.0,
    moving_threshold_m=1.0,
)
UNKNOWN = 3


def _objects(heading: float, boxes: list[tuple[int, T, float, float, float]]):
    """Two ego frames at (10, 5) and (0, 0) with ``heading``; boxes (frame, cat, ahead, left, length)
    given relative to the ego box centre along/across the heading."""
    ex, ey = np.array([10.0, 0.0]), np.array([5.0, 0.0])
    h = np.full(2, heading)
    f = np.array([b[0] for b in boxes])
    ahead, left = np.array([b[2] for b in boxes]), np.array([b[3] for b in boxes])
    ahead_axle = ahead + EGO_REAR_AXLE_TO_CENTER_M
    x = ex[f] + np.cos(heading) * ahead_axle - np.sin(heading) * left
    y = ey[f] + np.sin(heading) * ahead_axle + np.cos(heading) * left
    return object_descriptors(
        ex,
        ey,
        h,
        f,
        np.array([int(b[1]) for b in boxes]),
        x,
        y,
        np.array([b[4] for b in boxes]),
        np.full(len(f), 2.0),
        np.zeros(len(f)),
        CFG,
    )


@pytest.mark.parametrize("heading", [0.0, 1.0, -2.5])
def test_lead_vehicle_20m_ahead_and_60m_not_counted(heading: float) -> None:
    d = _objects(
        heading,
        [
            (0, T.VEHICLE, 20.0, 0.3, 4.0),  # lead
            (0, T.VEHICLE, 60.0, 0.0, 4.0),  # further ahead, outside the 50 m count
            (0, T.VEHICLE, 10.0, 5.0, 4.0),  # adjacent lane: counted, not the lead
            (0, T.PEDESTRIAN, -30.0, 20.0, 0.5),
            (0, T.TRAFFIC_CONE, 3.0, -3.0, 0.3),
            (0, T.BICYCLE, 49.0, 0.0, 1.8),  # inside 50 m
            (1, T.VEHICLE, -10.0, 0.0, 4.0),  # behind: no lead
        ],
    )
    assert d.num_vehicles.tolist() == [2, 1]
    assert d.num_pedestrians.tolist() == [1, 0]
    assert d.num_cyclists.tolist() == [1, 0]
    assert d.num_static.tolist() == [1, 0]
    assert d.has_lead.tolist() == [True, False]
    assert d.lead_gap_m[0] == pytest.approx(20.0 - EGO_LENGTH_M / 2 - 2.0)
    assert np.isnan(d.lead_gap_m[1])


def test_lead_beyond_max_gap_is_none() -> None:
    d = _objects(0.0, [(0, T.VEHICLE, 100.0, 0.0, 4.0)])
    assert not d.has_lead[0] and d.num_vehicles[0] == 0


def test_future_displacement() -> None:
    ts = np.arange(200, dtype=np.int64) * 50_000
    x = np.where(np.arange(200) < 100, 0.0, (np.arange(200) - 100) * 0.25)  # still, then 5 m/s
    disp = future_displacement(ts, x, np.zeros(200), np.array([0, 150, 199]), 8.0)
    # frame 0: t=8 s is frame 160 -> x = 15; frame 150 and 199: horizon clipped at the log end
    assert disp.tolist() == pytest.approx([15.0, (199 - 150) * 0.25, 0.0])


def test_future_lateral_is_in_the_ego_frame() -> None:
    # a quarter circle of radius 10 m turning left, heading north at the start
    theta = np.linspace(0.0, np.pi / 2, 161)
    ts = np.arange(161, dtype=np.int64) * 50_000
    x, y = -10.0 + 10.0 * np.cos(theta), 10.0 * np.sin(theta)
    heading = np.pi / 2 + theta
    lat = future_lateral(ts, x, y, heading, np.array([0, 160]), 8.0)
    # frame 0 heads +y: the end point (-10, 10) lies 10 m to its left; the last frame has no future
    assert lat.tolist() == pytest.approx([10.0, 0.0], abs=1e-9)
    right = future_lateral(ts, -x, y, np.pi - heading, np.array([0]), 8.0)  # the mirror: a right turn
    assert right[0] == pytest.approx(-10.0)


def test_next_true_index() -> None:
    assert next_true_index(np.array([0, 1, 0, 0, 1, 0], bool)).tolist() == [1, 1, 4, 4, 4, 6]


def test_route_descriptors_light_and_distance() -> None:
    t = 50
    s = np.arange(t, dtype=float) * 2.0  # 2 m per pose
    inside = np.zeros(t, bool)
    inside[20:25] = True  # intersection entered at s = 40 m
    conn = np.where(inside, 7, -1)
    frames = np.array([0, 10, 22, 30])
    # statuses exist for connector 7 at frames 1 and 2 (index into `frames`), another connector at 0
    r = route_descriptors(
        s, inside, conn, frames, np.array([0, 1, 1, 2]), np.array([9, 7, 9, 7]), np.array([2, 2, 0, 1]), CFG, UNKNOWN
    )
    assert r.intersection_distance_m[:3].tolist() == [40.0, 20.0, 0.0]
    assert np.isnan(r.intersection_distance_m[3])  # past the last intersection
    assert r.light_connector_id.tolist() == [7, 7, 7, -1]
    assert r.light_status.tolist() == [UNKNOWN, 2, 1, UNKNOWN]


def test_route_lookahead_limits() -> None:
    s = np.arange(100, dtype=float) * 2.0
    inside = np.zeros(100, bool)
    inside[80:] = True  # at 160 m
    r = route_descriptors(
        s,
        inside,
        np.where(inside, 3, -1),
        np.array([0, 20, 60]),
        np.zeros(0, int),
        np.zeros(0, int),
        np.zeros(0, int),
        CFG,
        UNKNOWN,
    )
    assert np.isnan(r.intersection_distance_m[0])  # 160 m > 100 m horizon
    assert r.intersection_distance_m[2] == 40.0
    assert np.isnan(r.intersection_distance_m[1])  # 120 m > 100 m
    assert r.light_connector_id.tolist() == [-1, -1, 3]  # only 40 m is within the 60 m lookahead


def test_traversal_connector_is_the_branch_driven() -> None:
    # Two connectors share the entry point (0, 0): straight to (20, 0) and left to (10, 10).
    straight = shapely.linestrings([[0, 0], [10, 0], [20, 0]])
    left = shapely.linestrings([[0, 0], [7, 3], [10, 10]])
    rm = RouteMap(
        PolygonIndex([shapely.box(0, -5, 20, 12)]),
        np.array([11, 12]),
        STRtree(np.array([straight, left], dtype=object)),
    )
    xy = np.stack([np.arange(-5, 25, 1.0), np.zeros(30)], axis=1)  # the ego drives straight
    inside = rm.in_intersection(xy)
    conn = traversal_connectors(inside, xy, rm)
    assert inside.sum() == 21
    assert set(conn[inside].tolist()) == {11} and set(conn[~inside].tolist()) == {-1}
