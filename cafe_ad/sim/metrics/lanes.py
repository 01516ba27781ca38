"""Per-frame lane / lane-connector assignment of the ego, shared by several metrics.

Follows nuplan-devkit ``metrics/utils/route_extractor.py``:

- ``route_objects`` of a point: the lane holding it (the first, where lanes overlap), else every
  lane connector holding it (``get_current_route_objects``).
- ``driven_route``: per frame, keep the previous frame's objects that still hold the point, or
  (with a single previous object) its successors that do; else search the map afresh, keeping
  the previous connectors within 5 m when the new point is on another connector or on an
  intersection without any; then ``remove_extra_lane_connectors`` culls ambiguous connector
  sets backwards (``get_route``).
- ``corner_states``: the same assignment for the 4 box corners with a shared candidate set
  (``extract_corners_route``), then the "common or connected" object set of the corners:
  all four in one object, or the rear corners in one object/its successor and each front corner
  in that object/its predecessor (``extract_common_or_connecting_route_objs``).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
import shapely

from cafe_ad.geometry import Corner
from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.nuplan.polygon_index import PolygonIndex, as_points

RouteObjects = tuple[str, ...]
CornerState = Optional[frozenset]
"""Common/connected ids of the 4 corners: non-empty = in common or connected objects,
empty = all corners off every lane, None = the corners are in different, unconnected objects."""


class LaneIndex:
    """Point-in-lane queries over one map's lanes and lane connectors (built once per map)."""

    def __init__(self, map_api: MapAPI):
        self.map_api = map_api
        ids = list(map_api.lane_ids) + list(map_api.lane_connector_ids)
        infos = [map_api.lane_or_connector(i) for i in ids]
        # a connector without a polygon is found through its baseline, as in MapAPI
        geoms = [i.polygon if i.polygon is not None else shapely.LineString(i.centerline) for i in infos]
        self.ids = np.array(ids, dtype=object)
        self.is_connector = {i.id: i.is_connector for i in infos}
        self.geometry = dict(zip(ids, geoms))
        self.successors = {i.id: i.successors for i in infos}
        self.predecessors = {i.id: i.predecessors for i in infos}
        self._order = {i: k for k, i in enumerate(ids)}
        self._baselines: dict[str, shapely.LineString] = {}
        self._index = PolygonIndex(geoms)

    def containing(self, points: np.ndarray) -> list[frozenset]:
        """Per (N, 2) point, the ids of every lane and connector whose polygon holds it."""
        pts = as_points(points)
        out: list[set] = [set() for _ in range(len(pts))]
        if len(self.ids):
            p, g = self._index.pairs(pts)
            for i, j in zip(p.tolist(), g.tolist()):
                out[i].add(self.ids[j])
        return [frozenset(s) for s in out]

    def route_objects(self, holding: frozenset) -> RouteObjects:
        """The devkit's get_current_route_objects on a point's holding set."""
        ordered = sorted(holding, key=self._order.__getitem__)
        lanes = [i for i in ordered if not self.is_connector[i]]
        return (lanes[0],) if lanes else tuple(ordered)

    def in_intersection(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: is each point inside an intersection polygon."""
        return self.map_api.in_intersection(points)

    def baseline(self, object_id: str) -> shapely.LineString:
        """The object's baseline path as a LineString (cached)."""
        line = self._baselines.get(object_id)
        if line is None:
            line = self._baselines[object_id] = shapely.LineString(self.map_api.baseline_path(object_id))
        return line

    def distance(self, object_id: str, point: np.ndarray) -> float:
        return float(shapely.distance(self.geometry[object_id], shapely.Point(*point)))


_INDEXES: "weakref.WeakKeyDictionary[MapAPI, LaneIndex]" = weakref.WeakKeyDictionary()


def lane_index(map_api: MapAPI) -> LaneIndex:
    """The cached LaneIndex of a map."""
    if map_api not in _INDEXES:
        _INDEXES[map_api] = LaneIndex(map_api)
    return _INDEXES[map_api]


def _with_candidates(index: LaneIndex, holding: frozenset, candidates: Sequence[str]) -> list[str]:
    hit = [c for c in candidates if c in holding]
    if not hit and len(candidates) == 1:
        hit = [s for s in index.successors[candidates[0]] if s in holding]
    return hit


def _remove_extra_lane_connectors(index: LaneIndex, route: list[RouteObjects]) -> list[RouteObjects]:
    rev = route[::-1]
    for k in range(1, len(rev)):
        current = rev[k]  # the original entry: the devkit keeps testing it after a replacement
        if len(current) <= 1:
            continue
        later = rev[k - 1]
        if len(current) > len(later) and all(o in current for o in later):
            rev[k] = later
        if later and not index.is_connector[later[0]]:
            keep = tuple(o for o in current if o in index.predecessors[later[0]])
            if keep:
                rev[k] = keep
    return rev[::-1]


def driven_route(index: LaneIndex, points: np.ndarray, proximal_m: float) -> list[RouteObjects]:
    """Per (T, 2) point, the lanes/connectors of the devkit's ``get_route``."""
    holding = index.containing(points)
    in_inter = index.in_intersection(points)
    route: list[RouteObjects] = []
    current: list[str] = []
    for k, point in enumerate(np.asarray(points)):
        if current:
            current = _with_candidates(index, holding[k], current)
        if not current:
            current = list(index.route_objects(holding[k]))
            prev = route[-1] if route else ()
            on_connector = bool(current) and index.is_connector[current[0]]
            if k > 1 and prev and index.is_connector[prev[0]] and (on_connector or (not current and in_inter[k])):
                near = [o for o in prev if index.distance(o, point) < proximal_m]
                if near:
                    current = near
        route.append(tuple(current))
    return _remove_extra_lane_connectors(index, route)


def _corner_routes(index: LaneIndex, corners: np.ndarray) -> list[list[RouteObjects]]:
    """Per frame, the objects of each of the 4 corners (devkit ``extract_corners_route``)."""
    holding = index.containing(corners.reshape(-1, 2))
    n = len(corners)
    out: list[list[RouteObjects]] = []
    candidates: list[str] = []
    for k in range(n):
        frame: list[RouteObjects] = []
        next_candidates: list[str] = []
        for c in range(4):
            h = holding[4 * k + c]
            objs = _with_candidates(index, h, candidates) if candidates else []
            if not objs:
                objs = list(index.route_objects(h))
                if k == 1:  # the devkit grows the candidate set on its second frame only
                    candidates += [o for o in objs if o not in candidates]
            next_candidates += [o for o in objs if o not in next_candidates]
            frame.append(tuple(objs))
        out.append(frame)
        candidates = next_candidates
    return out


def _common_or_connected(index: LaneIndex, corner_objs: list[RouteObjects]) -> CornerState:
    sets = [set(o) for o in corner_objs]
    empty = [not s for s in sets]
    if all(empty):
        return frozenset()
    if any(empty):
        return None
    common = set.intersection(*sets)
    if common:
        return frozenset(common)
    fl, rl, rr, fr = (sets[c] for c in (Corner.FRONT_LEFT, Corner.REAR_LEFT, Corner.REAR_RIGHT, Corner.FRONT_RIGHT))
    grow = lambda s, edges: s | {e for o in s for e in edges[o]}  # noqa: E731
    rr_out, rl_out = grow(rr, index.successors), grow(rl, index.successors)
    if not ((rl & rr_out) | (rr & rl_out)):
        return None
    fl_in, fr_in = grow(fl, index.predecessors), grow(fr, index.predecessors)
    connected = (fl_in & rr_out) & (fr_in & rl_out)
    return frozenset(connected) if connected else None


def corner_states(index: LaneIndex, corners: np.ndarray) -> list[CornerState]:
    """Per frame of (T, 4, 2) corners, the common-or-connected state (see ``CornerState``)."""
    return [_common_or_connected(index, f) for f in _corner_routes(index, corners)]


@dataclass(frozen=True)
class EgoLanes:
    """The ego's lanes over T frames.

    Attributes:
        center_route: per frame, the lanes/connectors of the box centre (driven_route).
        corner_state: per frame, the corners' CornerState.
        in_common_or_connected: (T,) bool, corner_state non-empty (the devkit's
            ``timestamps_in_common_or_connected_route_objs``).
        rear_axle_in_intersection: (T,) bool.
        corners_in_lane: (T, 4) bool, corner in some lane or connector.
    """

    center_route: list[RouteObjects]
    corner_state: list[CornerState]
    in_common_or_connected: np.ndarray
    rear_axle_in_intersection: np.ndarray
    corners_in_lane: np.ndarray


def ego_lanes(
    index: LaneIndex, center_xy: np.ndarray, rear_axle_xy: np.ndarray, corners: np.ndarray, proximal_m: float
) -> EgoLanes:
    """Compute EgoLanes for one ego trace."""
    states = corner_states(index, corners)
    holding = index.containing(corners.reshape(-1, 2))
    return EgoLanes(
        center_route=driven_route(index, center_xy, proximal_m),
        corner_state=states,
        in_common_or_connected=np.array([bool(s) for s in states], dtype=bool),
        rear_axle_in_intersection=index.in_intersection(rear_axle_xy),
        corners_in_lane=np.array([bool(h) for h in holding], dtype=bool).reshape(-1, 4),
    )
