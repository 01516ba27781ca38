"""Route lanes and the devkit's breadth-first route plan over the lane graph.

The route is a list of ROADBLOCK / ROADBLOCK_CONNECTOR ids; its lanes are the interiors of those
roadblocks. ``bfs_route_plan`` mirrors devkit ``BreadthFirstSearch``: level-by-level over
``outgoing_edges`` restricted to route lanes, goal = a lane of the last route roadblock at depth
= number of roadblocks; the longest route found otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from cafe_ad.nuplan.map_api import LaneInfo, MapAPI


@dataclass(frozen=True)
class RouteLanes:
    """The lanes / connectors of a route.

    Attributes:
        roadblock_ids: the route roadblocks found in the map, in order.
        lanes_per_roadblock: lane / connector ids inside each of them.
        lane_ids: every route lane / connector id (a frozenset, for membership tests).
    """

    roadblock_ids: tuple[str, ...]
    lanes_per_roadblock: tuple[tuple[str, ...], ...]
    lane_ids: frozenset[str]

    @classmethod
    def build(cls, api: MapAPI, route_roadblock_ids: tuple[str, ...]) -> "RouteLanes":
        """Route roadblocks unknown to the map are skipped (routes may run beyond a map crop)."""
        blocks, lanes = [], []
        known_rb, known_rbc = set(api.roadblock_ids), set(api.roadblock_connector_ids)
        for rid in route_roadblock_ids:
            rid = str(rid)
            if rid in known_rb:
                info = api.roadblock(rid)
            elif rid in known_rbc:
                info = api.roadblock_connector(rid)
            else:
                continue
            blocks.append(rid)
            lanes.append(tuple(info.interior_ids))
        return cls(tuple(blocks), tuple(lanes), frozenset(i for ls in lanes for i in ls))

    def __len__(self) -> int:
        return len(self.roadblock_ids)


def _usable(api: MapAPI, lane_id: str) -> bool:
    return len(api.lane_or_connector(lane_id).centerline) >= 2


def start_lane_devkit(api: MapAPI, route: RouteLanes, center_xy: np.ndarray) -> tuple[str, int]:
    """The devkit IDM planner's start edge: the first lane of route roadblock 0 or 1 holding the ego
    centre, else the route lane nearest to it (polygon distance). Returns (lane id, roadblock index)."""
    point = shapely.Point(float(center_xy[0]), float(center_xy[1]))
    for k, lanes in enumerate(route.lanes_per_roadblock[:2]):
        for lid in lanes:
            poly = api.lane_or_connector(lid).polygon
            if poly is not None and poly.intersects(point) and _usable(api, lid):
                return lid, k
    best, best_k, best_d = None, 0, np.inf
    for k, lanes in enumerate(route.lanes_per_roadblock):
        for lid in lanes:
            info: LaneInfo = api.lane_or_connector(lid)
            geom = info.polygon if info.polygon is not None else shapely.LineString(info.centerline)
            d = float(geom.distance(point))
            if d < best_d and _usable(api, lid):
                best, best_k, best_d = lid, k, d
    if best is None:
        raise ValueError("the route has no lane with a baseline")
    return best, best_k


def bfs_route_plan(api: MapAPI, route: RouteLanes, start_lane: str, start_block: int) -> tuple[list[str], bool]:
    """Lane ids from ``start_lane`` to a lane of the last route roadblock (devkit BFS).

    Returns:
        (path, found): ``found`` False means the goal depth was not reached and the longest path
        explored is returned. Paths reaching the same lane at the same depth are merged (the first,
        in successor order, wins), which keeps the search linear without changing its answer's depth.
    """
    target_lanes = set(route.lanes_per_roadblock[-1])
    target_depth = len(route) - start_block
    parent: dict[tuple[int, str], tuple[int, str] | None] = {(1, start_lane): None}
    frontier = [start_lane]
    depth, last = 1, (1, start_lane)
    while frontier:
        if depth == target_depth:
            for lid in frontier:
                if lid in target_lanes:
                    return _unwind(parent, (depth, lid)), True
        if depth >= target_depth:
            break
        nxt: list[str] = []
        seen: set[str] = set()
        for lid in frontier:
            for succ in api.successors(lid):
                if succ in route.lane_ids and succ not in seen and _usable(api, succ):
                    seen.add(succ)
                    parent[(depth + 1, succ)] = (depth, lid)
                    nxt.append(succ)
        if not nxt:
            break
        depth, frontier = depth + 1, nxt
        last = (depth, frontier[0])
    return _unwind(parent, last), False


def _unwind(parent: dict, key: tuple[int, str]) -> list[str]:
    out = []
    node = key
    while node is not None:
        out.append(node[1])
        node = parent[node]
    return out[::-1]
