"""Routes over a ``RoadNetwork``: random and shortest lane paths, roadblock ids, crosswalk crossings."""

from __future__ import annotations

import heapq
from typing import Sequence

import numpy as np
import shapely

from cafe_ad.synth.roadnet import RoadNetwork


def route_length(net: RoadNetwork, lane_ids: Sequence[int]) -> float:
    """Total centerline length of a lane path, metres."""
    return float(sum(net.lanes[i].length for i in lane_ids))


def is_connected(net: RoadNetwork, lane_ids: Sequence[int]) -> bool:
    """True when every lane of the path is a successor of the one before it."""
    return all(b in net.lanes[a].successors for a, b in zip(lane_ids[:-1], lane_ids[1:]))


def random_route(net: RoadNetwork, rng: np.random.Generator, start_lane: int,
                 min_length_m: float) -> list[int]:
    """A random lane path from ``start_lane`` (included) over successors, at least ``min_length_m``
    long. Lanes not yet on the path are preferred, so the walk does not circle when it can go on.

    Raises ValueError at a lane without successors before the length is reached.
    """
    path, seen = [start_lane], {start_lane}
    total = net.lanes[start_lane].length
    while total < min_length_m:
        succ = net.lanes[path[-1]].successors
        if not succ:
            raise ValueError(f"lane {path[-1]} has no successor; route stops at {total:.1f} m")
        fresh = [s for s in succ if s not in seen]
        pool = fresh or list(succ)
        nxt = int(pool[rng.integers(len(pool))])
        path.append(nxt)
        seen.add(nxt)
        total += net.lanes[nxt].length
    return path


def shortest_route(net: RoadNetwork, start_lane: int, goal_lane: int) -> list[int] | None:
    """The shortest lane path (by centerline length) from ``start_lane`` to ``goal_lane``, or None."""
    dist, prev = {start_lane: 0.0}, {}
    heap = [(0.0, start_lane)]
    while heap:
        d, lid = heapq.heappop(heap)
        if lid == goal_lane:
            path = [lid]
            while path[-1] != start_lane:
                path.append(prev[path[-1]])
            return path[::-1]
        if d > dist[lid]:
            continue
        for s in net.lanes[lid].successors:
            nd = d + net.lanes[s].length
            if nd < dist.get(s, np.inf):
                dist[s], prev[s] = nd, lid
                heapq.heappush(heap, (nd, s))
    return None


def roadblock_route(net: RoadNetwork, lane_ids: Sequence[int]) -> list[int]:
    """The roadblock (and roadblock-connector) ids a lane path runs through, in order, without
    repeats of consecutive ids (a lane change stays in one roadblock) — a scene's roadblock_ids."""
    out: list[int] = []
    for lid in lane_ids:
        rb = net.lanes[lid].roadblock_id
        if not out or out[-1] != rb:
            out.append(rb)
    return out


def crosswalk_crossings(net: RoadNetwork) -> dict[int, tuple[int, ...]]:
    """Crosswalk id -> ids of the lanes and connectors whose centerline crosses it (sorted)."""
    ids = np.array(sorted(net.lanes), np.int64)
    lines = [shapely.LineString(net.lanes[i].centerline) for i in ids]
    tree = shapely.STRtree(lines)
    walks = net.area_list("crosswalk")
    if not walks:
        return {}
    pairs = tree.query([a.polygon for a in walks], predicate="intersects")  # (2, K): walk, lane
    out: dict[int, list[int]] = {a.id: [] for a in walks}
    for w, k in zip(*pairs):
        out[walks[w].id].append(int(ids[k]))
    return {k: tuple(sorted(v)) for k, v in out.items()}
