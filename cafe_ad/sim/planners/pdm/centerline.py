"""PDM-Closed's centreline: Dijkstra over route lanes, computed once per scenario.

tuplan ``AbstractPDMPlanner._get_discrete_centerline`` / ``_route_planner``:
- starting lane: among on-route lanes holding the rear axle, the one with minimal heading error;
  else the route lane nearest to it;
- Dijkstra (edge cost = baseline length of the lane entered) to a lane of the route roadblock
  ``lookahead_roadblocks`` positions ahead (or the last one); if unreachable, the cheapest of the
  deepest paths found;
- the centreline is the concatenation of the path's baselines (the **rear axle** rides on it).

Not reproduced: tuplan's iteration-0 route *correction* (backward/forward roadblock BFS when ego
starts off-route, gap filling, loop cutting); a start off the route falls back to the nearest
route lane.
"""

from __future__ import annotations

import heapq

import numpy as np
import shapely

from cafe_ad.geometry import wrap_angle
from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.sim.planners.path import PathArray, concat_baselines
from cafe_ad.sim.planners.route import RouteLanes


def _block_index(route: RouteLanes) -> dict[str, int]:
    """Lane id -> index of the first route roadblock holding it."""
    out: dict[str, int] = {}
    for k, lanes in enumerate(route.lanes_per_roadblock):
        for lid in lanes:
            out.setdefault(lid, k)
    return out


def _length(api: MapAPI, lane_id: str) -> float:
    line = api.baseline_path(lane_id)
    return float(np.linalg.norm(np.diff(line, axis=0), axis=1).sum()) if len(line) >= 2 else 0.0


def starting_lane(api: MapAPI, route: RouteLanes, rear_axle_xy: np.ndarray, heading: float) -> str | None:
    """Route lane holding the rear axle with minimal heading error, else the nearest route lane."""
    point = shapely.Point(float(rear_axle_xy[0]), float(rear_axle_xy[1]))
    best, best_err, near, near_d = None, np.inf, None, np.inf
    for lid in sorted(route.lane_ids, key=int):
        info = api.lane_or_connector(lid)
        if len(info.centerline) < 2:
            continue
        geom = info.polygon if info.polygon is not None else shapely.LineString(info.centerline)
        d = float(geom.distance(point))
        if d <= 0.0:
            path = PathArray.from_points(info.centerline)
            s = path.project(np.asarray(rear_axle_xy)[None])
            err = abs(float(wrap_angle(path.heading_at(s)[0] - heading)))
            if err < best_err:
                best, best_err = lid, err
        if d < near_d:
            near, near_d = lid, d
    return best if best is not None else near


def dijkstra_lanes(api: MapAPI, route: RouteLanes, start: str, lookahead: int) -> list[str]:
    """Cheapest lane path from ``start`` to the goal roadblock (see the module docstring)."""
    block = _block_index(route)
    goal = min(block[start] + lookahead, len(route) - 1)
    heap = [(0.0, 0, start)]
    parent: dict[str, str | None] = {start: None}
    cost = {start: 0.0}
    tie = 1
    best_deep = (block[start], 0.0, start)  # (depth, -cost ordering handled below, lane)
    while heap:
        c, _, lid = heapq.heappop(heap)
        if c > cost[lid]:
            continue
        depth = block[lid]
        if depth >= goal:
            return _unwind(parent, lid)
        if depth > best_deep[0] or (depth == best_deep[0] and c < best_deep[1]):
            best_deep = (depth, c, lid)
        for succ in api.successors(lid):
            if succ not in block or block[succ] < depth or len(api.baseline_path(succ)) < 2:
                continue
            nc = c + _length(api, succ)
            if nc < cost.get(succ, np.inf):
                cost[succ], parent[succ] = nc, lid
                heapq.heappush(heap, (nc, tie, succ))
                tie += 1
    return _unwind(parent, best_deep[2])


def _unwind(parent: dict[str, str | None], lid: str) -> list[str]:
    out = []
    node: str | None = lid
    while node is not None:
        out.append(node)
        node = parent[node]
    return out[::-1]


def pdm_centerline(
    api: MapAPI, route: RouteLanes, rear_axle_xy: np.ndarray, heading: float, lookahead: int
) -> tuple[PathArray | None, list[str]]:
    """(centreline, lane ids); (None, []) when the route has no usable lane."""
    start = starting_lane(api, route, rear_axle_xy, heading)
    if start is None:
        return None, []
    lanes = dijkstra_lanes(api, route, start, lookahead)
    return concat_baselines([api.baseline_path(l) for l in lanes]), lanes
