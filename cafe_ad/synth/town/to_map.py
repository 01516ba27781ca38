"""``RoadNetwork`` -> nuPlan map layers (``MapData``), every layer of ``LAYER_SCHEMAS`` filled.

fids are the network's ids (one counter, so unique within every layer): lanes and connectors
keep their ids in ``lanes_polygons`` / ``lane_connectors`` / ``baseline_paths`` /
``gen_lane_connectors_scaled_width_polygons``; roadblocks, intersections and areas theirs.
Only boundaries are new: numbered after the network's largest id, adjacent lanes of one
roadblock sharing the line between them.
"""

from __future__ import annotations

import numpy as np
import shapely

from cafe_ad.nuplan.map_layers import Layer, MapData, MapLayer, layers_from
from cafe_ad.synth.roadnet import Control, Lane, RoadNetwork
from cafe_ad.synth.town.areas import CARPARK, CROSSWALK, GENERIC_DRIVABLE, PUDO, ROAD_SEGMENT, STOP_LINE, WALKWAY
from cafe_ad.synth.town.geometry import strip_polygon

# boundaries.boundary_type_fid: the reference does not document the real value set, so every
# synthetic boundary carries one value; nothing in the devkit's map API reads it.
BOUNDARY_TYPE = 0

_AREA_LAYERS = {
    CROSSWALK: Layer.CROSSWALKS,
    WALKWAY: Layer.WALKWAYS,
    CARPARK: Layer.CARPARK_AREAS,
    ROAD_SEGMENT: Layer.ROAD_SEGMENTS,
    GENERIC_DRIVABLE: Layer.GENERIC_DRIVABLE_AREAS,
    PUDO: Layer.PUDO,
}


def _single_polygon(geom: shapely.Geometry) -> shapely.Polygon:
    """A Polygon for a layer that must hold Polygons (a union may split on float noise)."""
    if isinstance(geom, shapely.Polygon):
        return geom
    merged = geom.buffer(1e-6).buffer(-1e-6)  # close hairline gaps between touching pieces
    return merged if isinstance(merged, shapely.Polygon) else geom.convex_hull


def _boundaries(net: RoadNetwork) -> tuple[dict[int, tuple[int, int]], list[int], list[np.ndarray]]:
    """(lane id -> (left fid, right fid), boundary fids, boundary lines)."""
    next_fid = 1 + max(
        [*net.lanes, *net.roadblocks, *net.intersections, *(a.id for lst in net.areas.values() for a in lst)]
    )
    of: dict[int, tuple[int, int]] = {}
    fids: list[int] = []
    lines: list[np.ndarray] = []

    def new(line: np.ndarray) -> int:
        nonlocal next_fid
        fids.append(next_fid)
        lines.append(line)
        next_fid += 1
        return fids[-1]

    for ids in net.roadblocks.values():
        left_of_next = None
        for lid in sorted(ids, key=lambda i: net.lanes[i].lane_index):
            lane = net.lanes[lid]
            shared = lane.left_neighbor is not None and left_of_next is not None
            left = left_of_next if shared else new(lane.left_boundary)
            right = new(lane.right_boundary)
            of[lid] = (left, right)
            left_of_next = right if lane.right_neighbor is not None else None
    return of, fids, lines


def network_to_map(net: RoadNetwork, version: str) -> MapData:
    """Every map layer of ``net`` (a ``MapData`` in the network's UTM CRS)."""
    bnd, bfids, blines = _boundaries(net)
    lanes = [l for l in net.lanes.values() if not l.is_connector]
    conns = [l for l in net.lanes.values() if l.is_connector]
    poly = {l.id: strip_polygon(l.left_boundary, l.right_boundary) for l in net.lanes.values()}
    stops = {a.id for a in net.area_list(STOP_LINE)}

    def tl_stop(c: Lane) -> str | None:
        inter = net.intersections.get(c.intersection_id)
        lit = inter is not None and inter.control == Control.TRAFFIC_LIGHT
        return str(c.stop_line_id) if lit and c.stop_line_id in stops else None

    layers = [
        MapLayer.build(
            Layer.LANES,
            [l.id for l in lanes],
            [poly[l.id] for l in lanes],
            lane_fid=[l.id for l in lanes],
            lane_group_fid=[l.roadblock_id for l in lanes],
            lane_index=[l.lane_index for l in lanes],
            left_boundary_fid=[bnd[l.id][0] for l in lanes],
            right_boundary_fid=[bnd[l.id][1] for l in lanes],
            speed_limit_mps=[l.speed_limit_mps for l in lanes],
        ),
        MapLayer.build(
            Layer.LANE_CONNECTORS,
            [c.id for c in conns],
            [shapely.LineString(c.centerline) for c in conns],
            exit_lane_fid=[c.predecessors[0] for c in conns],
            entry_lane_fid=[c.successors[0] for c in conns],
            lane_group_connector_fid=[c.roadblock_id for c in conns],
            speed_limit_mps=[c.speed_limit_mps for c in conns],
            traffic_light_stop_line_fids=[tl_stop(c) for c in conns],
            intersection_fid=[c.intersection_id for c in conns],
        ),
        MapLayer.build(
            Layer.LANE_CONNECTOR_POLYGONS,
            [c.id for c in conns],
            [poly[c.id] for c in conns],
            lane_connector_fid=[c.id for c in conns],
            left_boundary_fid=[bnd[c.id][0] for c in conns],
            right_boundary_fid=[bnd[c.id][1] for c in conns],
        ),
        MapLayer.build(
            Layer.BASELINE_PATHS,
            list(net.lanes),
            [shapely.LineString(l.centerline) for l in net.lanes.values()],
            lane_fid=[None if l.is_connector else l.id for l in net.lanes.values()],
            lane_connector_fid=[l.id if l.is_connector else None for l in net.lanes.values()],
        ),
        MapLayer.build(
            Layer.BOUNDARIES,
            bfids,
            [shapely.LineString(b) for b in blines],
            boundary_type_fid=[BOUNDARY_TYPE] * len(bfids),
        ),
        *_roadblock_layers(net, poly),
        MapLayer.build(
            Layer.INTERSECTIONS,
            list(net.intersections),
            [i.polygon for i in net.intersections.values()],
            # Control's values follow the devkit's IntersectionType (0 default, 1 light, 2 stop sign)
            intersection_type_fid=[int(i.control) for i in net.intersections.values()],
        ),
        MapLayer.build(
            Layer.STOP_POLYGONS,
            [a.id for a in net.area_list(STOP_LINE)],
            [a.polygon for a in net.area_list(STOP_LINE)],
            stop_polygon_type_fid=[a.stop_type for a in net.area_list(STOP_LINE)],
        ),
    ]
    for kind, layer in _AREA_LAYERS.items():
        areas = net.area_list(kind)
        layers.append(MapLayer.build(layer, [a.id for a in areas], [a.polygon for a in areas]))
    data = MapData(net.location, version, net.epsg, layers_from(*layers))
    data.validate()
    return data


def _roadblock_layers(net: RoadNetwork, poly: dict[int, shapely.Polygon]) -> list[MapLayer]:
    groups, connectors = [], []
    for rb, ids in net.roadblocks.items():
        (connectors if net.lanes[ids[0]].is_connector else groups).append(rb)
    shape = {rb: _single_polygon(shapely.union_all([poly[i] for i in net.roadblocks[rb]])) for rb in net.roadblocks}
    first = {rb: net.lanes[net.roadblocks[rb][0]] for rb in connectors}
    return [
        MapLayer.build(Layer.LANE_GROUPS, groups, [shape[rb] for rb in groups]),
        MapLayer.build(
            Layer.LANE_GROUP_CONNECTORS,
            connectors,
            [shape[rb] for rb in connectors],
            from_lane_group_fid=[net.lanes[first[rb].predecessors[0]].roadblock_id for rb in connectors],
            to_lane_group_fid=[net.lanes[first[rb].successors[0]].roadblock_id for rb in connectors],
            intersection_fid=[first[rb].intersection_id for rb in connectors],
        ),
    ]
