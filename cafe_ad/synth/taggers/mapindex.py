"""Lookup tables and spatial indices of a RoadNetwork, built once per town for the taggers.

Lane attributes are id-indexed arrays (``lut[lane_id]``) so per-frame lane ids map to attributes
without Python loops; areas sit in shapely STRtrees for vectorized point/box queries.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
import shapely

from cafe_ad.synth.roadnet import Control, RoadNetwork, Turn

NO_TURN = -1  # ``turn`` of a lane that is not a connector


class StopType(enum.IntEnum):
    """stop_polygon_type_fid of a stop-line area (the convention of ``roadnet.Area``)."""

    PED_CROSSING = 0
    STOP_SIGN = 1
    TRAFFIC_LIGHT = 2


@dataclass
class MapIndex:
    """Tagger view of one town.

    Id-indexed arrays have length ``max_lane_id + 2``; index -1 (NO_LANE) hits the last slot,
    which holds the "no lane" value.

    Attributes:
        left_hand_traffic: the location drives on the left (cross turns are right turns).
        is_connector: bool. turn: int8 Turn or NO_TURN. bend: bool, a left/right/straight connector
            whose road has no other way on (a ring-road corner: the road bends, no one chooses a
            turn; nuPlan draws such a road as curved lanes). connector_control: int8 Control of the
            connector's intersection (NONE for lanes). lane_end_control: int8 Control of the stop
            line at the end of a lane (the entry of its successor connectors), NONE if none.
        left_neighbor, right_neighbor: int64 lane id or -1. width, length: float64 m.
        centerlines: lane id -> shapely LineString.
        path_keys: sorted int64 ``ego_lane * key_base + lane`` for every lane within the lane path
            (the lane itself and successors up to the configured depth).
        lane_ids, lane_polys: (L,) ids and polygons of non-connector lanes; lane_tree indexes them.
        drivable_tree: every lane, connector and drivable area.
        areas: kind -> STRtree of that area kind (None if the town has none); stop_types: (S,) int
            StopType of the stop-line polygons, aligned with ``areas['stop_line']``.
        intersection_tree, intersection_control: the intersections and their int8 Control.
    """

    left_hand_traffic: bool
    key_base: int
    is_connector: np.ndarray
    turn: np.ndarray
    bend: np.ndarray
    connector_control: np.ndarray
    lane_end_control: np.ndarray
    left_neighbor: np.ndarray
    right_neighbor: np.ndarray
    width: np.ndarray
    length: np.ndarray
    centerlines: dict[int, shapely.LineString]
    path_keys: np.ndarray
    lane_ids: np.ndarray
    lane_polys: np.ndarray
    lane_tree: shapely.STRtree
    drivable_tree: shapely.STRtree
    areas: dict[str, shapely.STRtree | None]
    stop_types: np.ndarray
    intersection_tree: shapely.STRtree | None
    intersection_control: np.ndarray

    def in_path(self, ego_lane: np.ndarray, lane: np.ndarray) -> np.ndarray:
        """Elementwise: ``lane`` belongs to the lane path of ``ego_lane`` (broadcasting; -1 never)."""
        keys = np.asarray(ego_lane, np.int64) * self.key_base + np.asarray(lane, np.int64)
        pos = np.searchsorted(self.path_keys, keys).clip(0, max(len(self.path_keys) - 1, 0))
        found = self.path_keys[pos] == keys if len(self.path_keys) else np.zeros(keys.shape, bool)
        return found & (np.asarray(ego_lane) >= 0) & (np.asarray(lane) >= 0)


def _lane_polygon(left: np.ndarray, right: np.ndarray) -> shapely.Polygon:
    poly = shapely.Polygon(np.concatenate([left, right[::-1]]))
    return poly if poly.is_valid else shapely.make_valid(poly).buffer(0)


def _lane_width(left: np.ndarray, right: np.ndarray) -> float:
    """Mean distance of the left boundary's vertices to the right boundary."""
    return float(shapely.distance(shapely.points(left), shapely.LineString(right)).mean())


def _tree(polys: list) -> shapely.STRtree | None:
    return shapely.STRtree(np.asarray(polys, dtype=object)) if polys else None


def build_map_index(net: RoadNetwork, lane_path_depth: int) -> MapIndex:
    """Precompute the tables of ``net``; ``lane_path_depth`` successor hops form the lane path."""
    lanes = net.lanes
    size = max(lanes) + 2  # + the NO_LANE slot at index -1
    is_conn = np.zeros(size, bool)
    turn = np.full(size, NO_TURN, np.int8)
    bend = np.zeros(size, bool)
    conn_ctrl = np.full(size, Control.NONE, np.int8)
    end_ctrl = np.full(size, Control.NONE, np.int8)
    left_nb = np.full(size, -1, np.int64)
    right_nb = np.full(size, -1, np.int64)
    width = np.zeros(size)
    length = np.zeros(size)

    def control_of(lane) -> Control:
        if lane.intersection_id is None or lane.intersection_id not in net.intersections:
            return Control.NONE
        return net.intersections[lane.intersection_id].control

    # where each road (roadblock) can go on to: one way only, and the road bends there
    def way_on(conn) -> object:
        nxt = [lanes[n].roadblock_id for n in conn.successors if n in lanes]
        return nxt[0] if nxt else ("connector", conn.id)

    ways: dict[int, set] = {}
    for lane in lanes.values():
        if not lane.is_connector:
            conns = [lanes[c] for c in lane.successors if c in lanes and lanes[c].is_connector]
            ways.setdefault(lane.roadblock_id, set()).update(way_on(c) for c in conns)

    for lid, lane in lanes.items():
        is_conn[lid] = lane.is_connector
        left_nb[lid] = -1 if lane.left_neighbor is None else lane.left_neighbor
        right_nb[lid] = -1 if lane.right_neighbor is None else lane.right_neighbor
        width[lid] = _lane_width(lane.left_boundary, lane.right_boundary)
        length[lid] = lane.length
        if lane.is_connector:
            turn[lid] = int(lane.turn)
            entering = {lanes[p].roadblock_id for p in lane.predecessors if p in lanes}
            bend[lid] = lane.turn != Turn.UTURN and bool(entering) and all(len(ways[r]) == 1 for r in entering)
            conn_ctrl[lid] = control_of(lane)
            continue
        stops = [control_of(lanes[s]) for s in lane.successors if s in lanes and lanes[s].stop_line_id is not None]
        # A lane feeding a signalised junction counts as signalised even if one branch is not.
        end_ctrl[lid] = max(stops, key=lambda c: (c == Control.TRAFFIC_LIGHT, c), default=Control.NONE)

    # Lane path: breadth-first successors (a map-level loop, not a per-frame one).
    keys = []
    for lid in lanes:
        frontier, seen = {lid}, {lid}
        for _ in range(lane_path_depth):
            frontier = {s for f in frontier for s in lanes[f].successors if s in lanes} - seen
            seen |= frontier
        keys.extend(lid * size + s for s in seen)

    plain = [lid for lid, ln in lanes.items() if not ln.is_connector]
    polys = {lid: _lane_polygon(ln.left_boundary, ln.right_boundary) for lid, ln in lanes.items()}
    drivable = list(polys.values()) + [
        a.polygon for k in ("road_segment", "generic_drivable") for a in net.areas.get(k, [])
    ]
    kinds = ("crosswalk", "walkway", "carpark", "pudo", "stop_line")
    isects = list(net.intersections.values())
    return MapIndex(
        left_hand_traffic=net.left_hand_traffic,
        key_base=size,
        is_connector=is_conn,
        turn=turn,
        bend=bend,
        connector_control=conn_ctrl,
        lane_end_control=end_ctrl,
        left_neighbor=left_nb,
        right_neighbor=right_nb,
        width=width,
        length=length,
        centerlines={lid: shapely.LineString(ln.centerline) for lid, ln in lanes.items()},
        path_keys=np.unique(np.asarray(keys, np.int64)),
        lane_ids=np.asarray(plain, np.int64),
        lane_polys=np.asarray([polys[i] for i in plain], dtype=object),
        lane_tree=shapely.STRtree(np.asarray([polys[i] for i in plain], dtype=object)),
        drivable_tree=shapely.STRtree(np.asarray(drivable, dtype=object)),
        areas={k: _tree([a.polygon for a in net.areas.get(k, [])]) for k in kinds},
        stop_types=np.asarray(
            [-1 if a.stop_type is None else a.stop_type for a in net.areas.get("stop_line", [])], np.int64
        ),
        intersection_tree=_tree([i.polygon for i in isects]),
        intersection_control=np.asarray([int(i.control) for i in isects], np.int8),
    )


__all__ = ["MapIndex", "StopType", "NO_TURN", "build_map_index"]
