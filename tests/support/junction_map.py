"""The straight two-lane road through one junction that the feature and simulator test worlds
share (tests/support/feature_world.py, tests/sim/world.py), each with its own length, speed
limits, lights and extra layers.

Local metres, shifted by the UTM offset (OX, OY) of Las Vegas: lane group 100 (lanes 1 at
y = 1.75 and 2 at y = 5.25) over x 0..XA, connectors 10 (1 -> 3) and 11 (2 -> 4) over x XA..XB
in lane group connector 300 and intersection 400, lane group 200 (lanes 3, 4) over x XB..x_end,
road segments 800 and 801. Boundaries 1000..1008: 1000-1002 beside group 100 (right to left),
1003-1005 beside group 200, 1006-1008 the connectors' left / right sides.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

from shapely.geometry import LineString, box

from cafe_ad.nuplan.map_layers import LOCATIONS, Layer, MapData, MapLayer, layers_from
from tests.support.nuplan_log import MAP_NAME

OX, OY = 664_000.0, 3_997_000.0
W = 3.5  # lane width
XA, XB = 100.0, 110.0  # the junction's entry and exit


def b(x0: float, y0: float, x1: float, y1: float):
    """A box in local metres, in map coordinates."""
    return box(OX + x0, OY + y0, OX + x1, OY + y1)


def line(*pts: tuple[float, float]) -> LineString:
    """A polyline through local points, in map coordinates."""
    return LineString([(OX + x, OY + y) for x, y in pts])


@dataclass(frozen=True)
class JunctionRoad:
    """What the two worlds' roads differ in.

    Attributes:
        x_end: where lane group 200 ends (m).
        lane_speed_limits: (4,) of lanes 1-4 (m/s; None: none mapped).
        connector_speed_limits: (2,) of connectors 10, 11 (m/s).
        stop_line_fids: (2,) traffic-light stop line of connectors 10, 11 (None: no light).
        reversed_boundary: boundary 1000 stored end to start (sides must be aligned to the
            centreline by the reader).
    """

    x_end: float
    lane_speed_limits: Sequence[Optional[float]]
    connector_speed_limits: Sequence[float]
    stop_line_fids: Sequence[Optional[str]] = (None, None)
    reversed_boundary: bool = False


def junction_map(road: JunctionRoad, *extra: MapLayer) -> MapData:
    """Las Vegas's map with ``road`` and the ``extra`` layers (crosswalks, stop polygons)."""
    xc = road.x_end
    lanes = MapLayer.build(
        Layer.LANES,
        [1, 2, 3, 4],
        [b(0, 0, XA, W), b(0, W, XA, 2 * W), b(XB, 0, xc, W), b(XB, W, xc, 2 * W)],
        lane_fid=[1, 2, 3, 4],
        lane_group_fid=[100, 100, 200, 200],
        lane_index=[1, 0, 1, 0],
        left_boundary_fid=[1001, 1002, 1004, 1005],
        right_boundary_fid=[1000, 1001, 1003, 1004],
        speed_limit_mps=list(road.lane_speed_limits),
    )
    ends = {10: ((XA, 0.5 * W), (XB, 0.5 * W)), 11: ((XA, 1.5 * W), (XB, 1.5 * W))}
    conns = MapLayer.build(
        Layer.LANE_CONNECTORS,
        [10, 11],
        [line(*ends[10]), line(*ends[11])],
        exit_lane_fid=[1, 2],
        entry_lane_fid=[3, 4],
        lane_group_connector_fid=[300, 300],
        speed_limit_mps=list(road.connector_speed_limits),
        traffic_light_stop_line_fids=list(road.stop_line_fids),
        intersection_fid=[400, 400],
    )
    lc_polys = MapLayer.build(
        Layer.LANE_CONNECTOR_POLYGONS,
        [20, 21],
        [b(XA, 0, XB, W), b(XA, W, XB, 2 * W)],
        lane_connector_fid=[10, 11],
        left_boundary_fid=[1006, 1007],
        right_boundary_fid=[1008, 1006],
    )
    paths = [((0, 0.5 * W), (XA, 0.5 * W)), ((0, 1.5 * W), (XA, 1.5 * W))]
    paths += [((XB, 0.5 * W), (xc, 0.5 * W)), ((XB, 1.5 * W), (xc, 1.5 * W))]
    baselines = MapLayer.build(
        Layer.BASELINE_PATHS,
        [31, 32, 33, 34, 40, 41],
        [line(*p) for p in paths] + [line(*ends[10]), line(*ends[11])],
        lane_fid=[1, 2, 3, 4, None, None],
        lane_connector_fid=[None, None, None, None, 10, 11],
    )
    first = ((XA, 0), (0, 0)) if road.reversed_boundary else ((0, 0), (XA, 0))
    bounds = MapLayer.build(
        Layer.BOUNDARIES,
        list(range(1000, 1009)),
        [
            line(*first),
            line((0, W), (XA, W)),
            line((0, 2 * W), (XA, 2 * W)),
            line((XB, 0), (xc, 0)),
            line((XB, W), (xc, W)),
            line((XB, 2 * W), (xc, 2 * W)),
            line((XA, W), (XB, W)),
            line((XA, 2 * W), (XB, 2 * W)),
            line((XA, 0), (XB, 0)),
        ],
        boundary_type_fid=[0] * 9,
    )
    layers = layers_from(
        lanes,
        conns,
        lc_polys,
        baselines,
        bounds,
        MapLayer.build(Layer.LANE_GROUPS, [100, 200], [b(0, 0, XA, 2 * W), b(XB, 0, xc, 2 * W)]),
        MapLayer.build(
            Layer.LANE_GROUP_CONNECTORS,
            [300],
            [b(XA, 0, XB, 2 * W)],
            from_lane_group_fid=[100],
            to_lane_group_fid=[200],
            intersection_fid=[400],
        ),
        MapLayer.build(Layer.INTERSECTIONS, [400], [b(XA, 0, XB, 2 * W)], intersection_type_fid=[1]),
        *extra,
        MapLayer.build(Layer.ROAD_SEGMENTS, [800, 801], [b(0, 0, XA, 2 * W), b(XB, 0, xc, 2 * W)]),
    )
    return MapData(MAP_NAME, LOCATIONS[MAP_NAME].version, LOCATIONS[MAP_NAME].epsg, dict(layers))
