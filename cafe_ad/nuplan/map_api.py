"""A nuPlan map API over ``MapData``: lane graph, roadblocks, area layers and spatial queries.

Semantics follow nuplan-devkit 1.2.2 ``NuPlanMap`` (``shared/reference/nuplan-format.md`` §2):

- ids are the GeoPackage fids as ``str``;
- a lane's successors are the connectors whose ``exit_lane_fid`` is the lane, its predecessors
  those whose ``entry_lane_fid`` is the lane; a connector's successor is its ``entry_lane_fid``
  lane and its predecessor its ``exit_lane_fid`` lane;
- left/right neighbours are ``lane_index`` -1/+1 in the same lane group (0 = leftmost);
- roadblocks are ``lane_groups_polygons``, roadblock connectors ``lane_group_connectors``;
- a connector's polygon comes from ``gen_lane_connectors_scaled_width_polygons``;
- the drivable area is the union of road segments, intersections, generic drivable areas and
  car parks.

Everything derived (objects, adjacency, STRtrees) is built once in the constructor; queries are
vectorized over arrays of points. A point on a polygon's edge counts as inside it (predicate
``intersects``), so a point on the shared edge of two adjacent lanes is in both.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from functools import cached_property
from typing import Iterable, Optional

import numpy as np
import shapely
from shapely import STRtree

from cafe_ad.nuplan.map_layers import DRIVABLE_AREA_LAYERS, Layer, MapData, MapLayer, StopPolygonType
from cafe_ad.nuplan.polygon_index import PolygonIndex, as_points

STOP_LINE_SEPARATOR = ","  # lane_connectors.traffic_light_stop_line_fids is comma-separated
_NO_XY = np.zeros((0, 2))


@dataclass(frozen=True)
class LaneInfo:
    """A lane or lane connector.

    Attributes:
        id: fid (str) in ``lanes_polygons`` or ``lane_connectors``.
        is_connector: True for a lane connector.
        roadblock_id: lane-group fid (lane) or lane-group-connector fid (connector).
        centerline: (N, 2) float64 baseline path in metres, driving direction ((0, 2) if none).
        left_boundary, right_boundary: (M, 2) float64 boundary polylines ((0, 2) if unknown).
        polygon: lane polygon, or the connector's scaled-width polygon (None if the map has none).
        speed_limit_mps: m/s, None where the map has NULL/NaN.
        successors, predecessors: ids of the next / previous lanes or connectors.
        left_neighbor, right_neighbor: adjacent lanes of the same lane group (lanes only).
        lane_index: 0 = leftmost lane of its group (None for connectors).
        intersection_id: the connector's intersection fid (None for lanes / none).
        stop_line_ids: stop_polygons fids controlling the connector's traffic light.
    """

    id: str
    is_connector: bool
    roadblock_id: str
    centerline: np.ndarray
    left_boundary: np.ndarray
    right_boundary: np.ndarray
    polygon: Optional[shapely.Geometry]
    speed_limit_mps: Optional[float]
    successors: tuple[str, ...]
    predecessors: tuple[str, ...]
    left_neighbor: Optional[str]
    right_neighbor: Optional[str]
    lane_index: Optional[int]
    intersection_id: Optional[str]
    stop_line_ids: tuple[str, ...]

    @property
    def has_traffic_lights(self) -> bool:
        return bool(self.stop_line_ids)


@dataclass(frozen=True)
class RoadblockInfo:
    """A roadblock (lane group) or roadblock connector (lane group connector).

    Attributes:
        id: fid (str) in ``lane_groups_polygons`` / ``lane_group_connectors``.
        is_connector: True for a roadblock connector.
        polygon: its polygon.
        interior_ids: lanes (by lane_index) or lane connectors (by fid) inside it.
        incoming, outgoing: roadblock-connector ids (roadblock) or roadblock ids (connector).
        intersection_id: the connector's intersection fid, else None.
    """

    id: str
    is_connector: bool
    polygon: shapely.Geometry
    interior_ids: tuple[str, ...]
    incoming: tuple[str, ...]
    outgoing: tuple[str, ...]
    intersection_id: Optional[str]


@dataclass(frozen=True)
class StopLineInfo:
    """A ``stop_polygons`` feature: id, type and polygon."""

    id: str
    type: StopPolygonType
    polygon: shapely.Geometry


@dataclass(frozen=True)
class PolygonObjects:
    """All features of one area layer: ids (N,) object array of str, geometry (N,) shapely."""

    layer: Layer
    ids: np.ndarray
    geometry: np.ndarray


@dataclass(frozen=True)
class NearestLanes:
    """Nearest lane or connector per query point: ids (N,) str, distance (N,) m, is_connector (N,)."""

    ids: np.ndarray
    distance: np.ndarray
    is_connector: np.ndarray


def _str_ids(fid: np.ndarray) -> np.ndarray:
    return np.asarray(fid, dtype=np.int64).astype(str).astype(object)


def _opt_id(value: float) -> Optional[str]:
    """A nullable id column value (float, NaN = NULL) as a str id."""
    return None if value is None or np.isnan(value) else str(int(value))


def _opt_speed(value: float) -> Optional[float]:
    return None if np.isnan(value) else float(value)


def _stop_type(value: int) -> StopPolygonType:
    """A stop_polygon_type_fid; codes outside the devkit's enum read as UNKNOWN."""
    known = value in StopPolygonType._value2member_map_
    return StopPolygonType(value) if known else StopPolygonType.UNKNOWN


def _split_stop_lines(text: Optional[str]) -> tuple[str, ...]:
    if not text:
        return ()
    return tuple(t.strip() for t in str(text).split(STOP_LINE_SEPARATOR) if t.strip())


def _coords(geometry: np.ndarray) -> list[np.ndarray]:
    """(K, 2) exterior/line coordinates of each geometry, in one vectorized extraction."""
    xy, index = shapely.get_coordinates(geometry, return_index=True)
    counts = np.bincount(index, minlength=len(geometry))
    return np.split(xy, np.cumsum(counts)[:-1]) if len(geometry) else []


class MapAPI:
    """Read-only queries over one location's map (coordinates in its projected CRS, metres)."""

    def __init__(self, data: MapData):
        data.validate()
        self.data = data
        self.location, self.version, self.epsg = data.location, data.version, data.epsg
        self._layers: dict[Layer, MapLayer] = {l: data.layer(l) for l in Layer}
        self._boundaries = dict(
            zip(self._layers[Layer.BOUNDARIES].fid.tolist(), _coords(self._layers[Layer.BOUNDARIES].geometry))
        )
        stops = self._layers[Layer.STOP_POLYGONS]
        self._stop_lines = {
            i: StopLineInfo(i, _stop_type(int(t)), g)
            for i, t, g in zip(_str_ids(stops.fid), stops.columns["stop_polygon_type_fid"], stops.geometry)
        }
        self._build_baselines()
        self._build_lanes()
        self._build_roadblocks()
        self._build_trees()

    # ---------------------------------------------------------------------------- construction

    def _build_baselines(self) -> None:
        bp = self._layers[Layer.BASELINE_PATHS]
        lines = _coords(bp.geometry)
        self._lane_baselines: dict[int, list[np.ndarray]] = defaultdict(list)
        self._conn_baselines: dict[int, list[np.ndarray]] = defaultdict(list)
        for lane, conn, xy in zip(bp.columns["lane_fid"], bp.columns["lane_connector_fid"], lines):
            if not np.isnan(lane):
                self._lane_baselines[int(lane)].append(xy)
            if not np.isnan(conn):
                self._conn_baselines[int(conn)].append(xy)

    def _boundary(self, fid: int) -> np.ndarray:
        return self._boundaries.get(int(fid), _NO_XY)

    def _build_lanes(self) -> None:
        lanes, conns = self._layers[Layer.LANES], self._layers[Layer.LANE_CONNECTORS]
        lc_poly = self._layers[Layer.LANE_CONNECTOR_POLYGONS]
        lane_succ: dict[int, list[str]] = defaultdict(list)
        lane_pred: dict[int, list[str]] = defaultdict(list)
        for c, exit_, entry in zip(
            conns.fid.tolist(), conns.columns["exit_lane_fid"].tolist(), conns.columns["entry_lane_fid"].tolist()
        ):
            lane_succ[exit_].append(str(c))
            lane_pred[entry].append(str(c))
        group, index = lanes.columns["lane_group_fid"], lanes.columns["lane_index"]
        slot = {(g, i): f for f, g, i in zip(lanes.fid.tolist(), group.tolist(), index.tolist())}

        self._lanes: dict[str, LaneInfo] = {}
        for k, f in enumerate(lanes.fid.tolist()):
            g, i = int(group[k]), int(index[k])
            left, right = slot.get((g, i - 1)), slot.get((g, i + 1))
            self._lanes[str(f)] = LaneInfo(
                id=str(f),
                is_connector=False,
                roadblock_id=str(g),
                centerline=(self._lane_baselines.get(f) or [_NO_XY])[0],
                left_boundary=self._boundary(lanes.columns["left_boundary_fid"][k]),
                right_boundary=self._boundary(lanes.columns["right_boundary_fid"][k]),
                polygon=lanes.geometry[k],
                speed_limit_mps=_opt_speed(lanes.columns["speed_limit_mps"][k]),
                successors=tuple(lane_succ.get(f, ())),
                predecessors=tuple(lane_pred.get(f, ())),
                left_neighbor=None if left is None else str(left),
                right_neighbor=None if right is None else str(right),
                lane_index=i,
                intersection_id=None,
                stop_line_ids=(),
            )

        poly_row = {f: k for k, f in enumerate(lc_poly.columns["lane_connector_fid"].tolist())}
        lc_left, lc_right = lc_poly.columns["left_boundary_fid"], lc_poly.columns["right_boundary_fid"]
        conn_lines = _coords(conns.geometry)
        self._connectors: dict[str, LaneInfo] = {}
        for k, f in enumerate(conns.fid.tolist()):
            p = poly_row.get(f)
            self._connectors[str(f)] = LaneInfo(
                id=str(f),
                is_connector=True,
                roadblock_id=str(int(conns.columns["lane_group_connector_fid"][k])),
                centerline=(self._conn_baselines.get(f) or [conn_lines[k]])[0],
                left_boundary=_NO_XY if p is None else self._boundary(lc_left[p]),
                right_boundary=_NO_XY if p is None else self._boundary(lc_right[p]),
                polygon=None if p is None else lc_poly.geometry[p],
                speed_limit_mps=_opt_speed(conns.columns["speed_limit_mps"][k]),
                successors=(str(int(conns.columns["entry_lane_fid"][k])),),
                predecessors=(str(int(conns.columns["exit_lane_fid"][k])),),
                left_neighbor=None,
                right_neighbor=None,
                lane_index=None,
                intersection_id=_opt_id(conns.columns["intersection_fid"][k]),
                stop_line_ids=_split_stop_lines(conns.columns["traffic_light_stop_line_fids"][k]),
            )

    def _build_roadblocks(self) -> None:
        groups, lgc = self._layers[Layer.LANE_GROUPS], self._layers[Layer.LANE_GROUP_CONNECTORS]
        interior: dict[str, list[LaneInfo]] = defaultdict(list)
        for lane in self._lanes.values():
            interior[lane.roadblock_id].append(lane)
        conn_interior: dict[str, list[str]] = defaultdict(list)
        for conn in self._connectors.values():
            conn_interior[conn.roadblock_id].append(conn.id)
        frm = _str_ids(lgc.columns["from_lane_group_fid"])
        to = _str_ids(lgc.columns["to_lane_group_fid"])
        lgc_ids = _str_ids(lgc.fid)
        incoming, outgoing = defaultdict(list), defaultdict(list)
        for c, a, b in zip(lgc_ids, frm, to):
            outgoing[a].append(c)
            incoming[b].append(c)
        self._roadblocks = {
            g: RoadblockInfo(
                g,
                False,
                geom,
                tuple(l.id for l in sorted(interior.get(g, []), key=lambda l: l.lane_index)),
                tuple(incoming.get(g, ())),
                tuple(outgoing.get(g, ())),
                None,
            )
            for g, geom in zip(_str_ids(groups.fid), groups.geometry)
        }
        self._roadblock_connectors = {
            c: RoadblockInfo(c, True, geom, tuple(conn_interior.get(c, ())), (a,), (b,), _opt_id(i))
            for c, geom, a, b, i in zip(lgc_ids, lgc.geometry, frm, to, lgc.columns["intersection_fid"])
        }

    def _build_trees(self) -> None:
        lanes = list(self._lanes.values()) + list(self._connectors.values())
        conn_lines = dict(
            zip(_str_ids(self._layers[Layer.LANE_CONNECTORS].fid), self._layers[Layer.LANE_CONNECTORS].geometry)
        )
        # a connector without a scaled-width polygon is found through its line
        geoms = [l.polygon if l.polygon is not None else conn_lines[l.id] for l in lanes]
        self._lane_tree_ids = np.array([l.id for l in lanes], dtype=object)
        self._lane_tree_is_connector = np.array([l.is_connector for l in lanes], dtype=bool)
        self._lane_index = PolygonIndex(geoms)
        drivable = [self._layers[l].geometry for l in DRIVABLE_AREA_LAYERS]
        self._drivable_geoms = np.concatenate(drivable) if drivable else np.zeros(0, object)
        self._drivable_index = PolygonIndex(self._drivable_geoms)
        self._layer_trees: dict[Layer, tuple[np.ndarray, STRtree]] = {}
        for layer, data in self._layers.items():
            geom = data.geometry
            if layer is Layer.LANE_CONNECTORS:  # the connector's polygon, as for the lane queries
                polys = [self._connectors[i].polygon for i in _str_ids(data.fid)]
                geom = np.array([g if p is None else p for p, g in zip(polys, data.geometry)], dtype=object)
            self._layer_trees[layer] = (_str_ids(data.fid), STRtree(geom))

    # ---------------------------------------------------------------------------- objects

    @property
    def lane_ids(self) -> tuple[str, ...]:
        return tuple(self._lanes)

    @property
    def lane_connector_ids(self) -> tuple[str, ...]:
        return tuple(self._connectors)

    @property
    def roadblock_ids(self) -> tuple[str, ...]:
        return tuple(self._roadblocks)

    @property
    def roadblock_connector_ids(self) -> tuple[str, ...]:
        return tuple(self._roadblock_connectors)

    def lane(self, lane_id: str) -> LaneInfo:
        return self._lanes[str(lane_id)]

    def lane_connector(self, connector_id: str) -> LaneInfo:
        return self._connectors[str(connector_id)]

    def lane_or_connector(self, object_id: str) -> LaneInfo:
        """A lane, else a connector, with that id (KeyError if neither)."""
        key = str(object_id)
        return self._lanes[key] if key in self._lanes else self._connectors[key]

    def successors(self, object_id: str) -> tuple[str, ...]:
        return self.lane_or_connector(object_id).successors

    def predecessors(self, object_id: str) -> tuple[str, ...]:
        return self.lane_or_connector(object_id).predecessors

    def neighbors(self, lane_id: str) -> tuple[Optional[str], Optional[str]]:
        """(left, right) neighbour lane ids of a lane."""
        lane = self.lane(lane_id)
        return lane.left_neighbor, lane.right_neighbor

    def speed_limit(self, object_id: str) -> Optional[float]:
        return self.lane_or_connector(object_id).speed_limit_mps

    def baseline_path(self, object_id: str) -> np.ndarray:
        return self.lane_or_connector(object_id).centerline

    def boundary(self, boundary_id: str) -> np.ndarray:
        return self._boundaries[int(boundary_id)]

    def roadblock(self, roadblock_id: str) -> RoadblockInfo:
        return self._roadblocks[str(roadblock_id)]

    def roadblock_connector(self, connector_id: str) -> RoadblockInfo:
        return self._roadblock_connectors[str(connector_id)]

    def stop_line(self, stop_line_id: str) -> StopLineInfo:
        return self._stop_lines[str(stop_line_id)]

    def traffic_light_stop_lines(self, connector_id: str) -> tuple[StopLineInfo, ...]:
        return tuple(self.stop_line(s) for s in self.lane_connector(connector_id).stop_line_ids)

    def has_traffic_lights(self, connector_id: str) -> bool:
        return self.lane_connector(connector_id).has_traffic_lights

    def polygons(self, layer: Layer) -> PolygonObjects:
        """Every feature of an area layer (crosswalks, walkways, intersections, ...)."""
        data = self._layers[Layer(layer)]
        return PolygonObjects(Layer(layer), _str_ids(data.fid), data.geometry)

    def crosswalks(self) -> PolygonObjects:
        return self.polygons(Layer.CROSSWALKS)

    def walkways(self) -> PolygonObjects:
        return self.polygons(Layer.WALKWAYS)

    def intersections(self) -> PolygonObjects:
        return self.polygons(Layer.INTERSECTIONS)

    def carpark_areas(self) -> PolygonObjects:
        return self.polygons(Layer.CARPARK_AREAS)

    def pudo(self) -> PolygonObjects:
        return self.polygons(Layer.PUDO)

    def stop_lines(self) -> PolygonObjects:
        return self.polygons(Layer.STOP_POLYGONS)

    @cached_property
    def drivable_area(self) -> shapely.Geometry:
        """Union of the drivable-area layers (computed on first use: costly on a real map)."""
        return shapely.union_all(self._drivable_geoms)

    # ---------------------------------------------------------------------------- queries

    def nearest_lanes(self, points: np.ndarray) -> NearestLanes:
        """Nearest lane/connector polygon of each (N, 2) point; distance 0 inside."""
        if len(self._lane_tree_ids) == 0:
            raise ValueError(f"map {self.location} has no lanes")
        (inp, hit), dist = self._lane_index.tree.query_nearest(
            as_points(points), return_distance=True, all_matches=False
        )
        order = np.argsort(inp, kind="stable")
        hit = hit[order]
        return NearestLanes(self._lane_tree_ids[hit], dist[order], self._lane_tree_is_connector[hit])

    def nearest_lane(self, x: float, y: float) -> tuple[str, float, bool]:
        """(id, distance in m, is_connector) of the lane or connector nearest to (x, y)."""
        res = self.nearest_lanes(np.array([[x, y]]))
        return str(res.ids[0]), float(res.distance[0]), bool(res.is_connector[0])

    def lanes_at(self, x: float, y: float) -> tuple[str, ...]:
        """Ids of the lanes and connectors whose polygon holds (x, y)."""
        hit = self._lane_index.pairs(np.array([[x, y]]))[1]
        return tuple(self._lane_tree_ids[hit])

    def is_in_lane_or_connector(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: is each (N, 2) point in some lane or connector polygon."""
        return self._lane_index.covered(points)

    def in_drivable_area(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: is each (N, 2) point in the drivable area."""
        return self._drivable_index.covered(points)

    @cached_property
    def intersection_index(self) -> PolygonIndex:
        """The intersection polygons, prepared once per map for every caller's point queries."""
        return PolygonIndex(self.intersections().geometry)

    def in_intersection(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: is each (N, 2) point inside (or on) an intersection polygon."""
        return self.intersection_index.covered(points)

    def distance_to_drivable(self, points: np.ndarray) -> np.ndarray:
        """(N,) float64 distance (m) of each point to the drivable area (0 inside; inf if none)."""
        pts = as_points(points)
        out = np.full(len(pts), np.inf)
        if len(self._drivable_geoms):
            (inp, _), dist = self._drivable_index.tree.query_nearest(pts, return_distance=True, all_matches=False)
            out[inp] = dist
        return out

    def objects_within(
        self, x: float, y: float, radius: float, layers: Iterable[Layer]
    ) -> dict[Layer, tuple[str, ...]]:
        """Ids per layer of the features within ``radius`` metres of (x, y), sorted by fid."""
        point = shapely.Point(x, y)
        out: dict[Layer, tuple[str, ...]] = {}
        for layer in layers:
            ids, tree = self._layer_trees[Layer(layer)]
            hit = np.sort(tree.query(point, predicate="dwithin", distance=radius))
            out[Layer(layer)] = tuple(ids[hit])
        return out

    # ---------------------------------------------------------------------------- consistency

    def check_graph(self) -> list[str]:
        """Problems of the lane graph (empty if consistent), one sentence each."""
        L = self._layers
        lanes, conns = L[Layer.LANES], L[Layer.LANE_CONNECTORS]
        problems: list[str] = []

        def missing(what: str, owners: np.ndarray, refs: np.ndarray, pool: np.ndarray, target: str):
            for o, r in zip(owners[~np.isin(refs, pool)].tolist(), refs[~np.isin(refs, pool)].tolist()):
                problems.append(f"{what} {o}: {target} {r} does not exist")

        missing("lane connector", conns.fid, conns.columns["exit_lane_fid"], lanes.fid, "exit lane")
        missing("lane connector", conns.fid, conns.columns["entry_lane_fid"], lanes.fid, "entry lane")
        missing("lane", lanes.fid, lanes.columns["lane_group_fid"], L[Layer.LANE_GROUPS].fid, "lane group")
        missing(
            "lane connector",
            conns.fid,
            conns.columns["lane_group_connector_fid"],
            L[Layer.LANE_GROUP_CONNECTORS].fid,
            "lane group connector",
        )
        lgc = L[Layer.LANE_GROUP_CONNECTORS]
        for col in ("from_lane_group_fid", "to_lane_group_fid"):
            missing("lane group connector", lgc.fid, lgc.columns[col], L[Layer.LANE_GROUPS].fid, "lane group")
        for f in lanes.fid[lanes.columns["lane_fid"] != lanes.fid].tolist():
            problems.append(f"lane {f}: lane_fid differs from its fid")
        bp = L[Layer.BASELINE_PATHS]
        both = ~np.isnan(bp.columns["lane_fid"]) == ~np.isnan(bp.columns["lane_connector_fid"])
        for f in bp.fid[both].tolist():
            problems.append(f"baseline path {f}: needs exactly one of lane_fid, lane_connector_fid")
        for kind, fids, paths in (
            ("lane", lanes.fid, self._lane_baselines),
            ("lane connector", conns.fid, self._conn_baselines),
        ):
            for f in fids.tolist():
                if len(paths.get(f, ())) != 1:
                    problems.append(f"{kind} {f}: has {len(paths.get(f, ()))} baseline paths, expected 1")
        for conn in self._connectors.values():
            if conn.polygon is None:
                problems.append(f"lane connector {conn.id}: no polygon in {Layer.LANE_CONNECTOR_POLYGONS}")
            for s in conn.stop_line_ids:
                if s not in self._stop_lines:
                    problems.append(f"lane connector {conn.id}: stop line {s} does not exist")
        return problems
