"""ego_progress_along_expert_route (weight 5) and ego_is_making_progress (multiplier), §2.5-2.6.

nuplan-devkit ``ego_progress_along_expert_route.py`` / ``ego_is_making_progress.py``:

- the expert route: the expert centre's route objects, consecutive repeats removed; one
  (roadblock polygon, baseline of the first object used in it) pair per distinct roadblock;
- per-frame progress, the same for ego and expert: inside the current roadblock, the change of
  the arc length on its baseline; else walk the later roadblocks: in one of them, progress =
  rest of the previous baseline + arc length into the new one from the projection of the
  previous baseline's end + the spans of the skipped roadblocks; in none, 0;
- ratio: 0 if ego progress < -threshold, else min(1, max(P_ego, thr) / max(P_expert, thr));
  1 when the expert has no lane at all. Making progress: ratio >= min_progress_ratio.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from cafe_ad.sim.metrics.lanes import RouteObjects
from cafe_ad.sim.metrics.registry import MetricValue, register


@dataclass(frozen=True)
class RouteBlocks:
    """R (roadblock, baseline) pairs of the expert route, in driving order."""

    roadblocks: np.ndarray  # (R,) shapely polygons
    baselines: np.ndarray  # (R,) shapely LineStrings

    def __len__(self) -> int:
        return len(self.roadblocks)


def simplify_route(route: list[RouteObjects]) -> list[RouteObjects]:
    """Drop empty entries and entries sharing an object with the last kept one (get_route_simplified)."""
    out: list[RouteObjects] = []
    for objs in route:
        if objs and (not out or not set(objs) & set(out[-1])):
            out.append(objs)
    return out


def route_blocks(map_api, index, route: list[RouteObjects]) -> RouteBlocks:
    """One pair per change of roadblock along the simplified route (first object of each entry)."""
    polys, lines, prev = [], [], None
    for objs in simplify_route(route):
        info = map_api.lane_or_connector(objs[0])
        if info.roadblock_id == prev:
            continue
        prev = info.roadblock_id
        rb = map_api.roadblock_connector(prev) if info.is_connector else map_api.roadblock(prev)
        polys.append(rb.polygon)
        lines.append(index.baseline(objs[0]))
    return RouteBlocks(np.array(polys, dtype=object), np.array(lines, dtype=object))


def _project(line, xy) -> float:
    return float(shapely.line_locate_point(line, shapely.Point(*xy)))


def per_frame_progress(blocks: RouteBlocks, xy: np.ndarray) -> np.ndarray:
    """(T,) progress per frame of (T, 2) positions along the route (devkit PerFrameProgressAlongRouteComputer)."""
    xy = np.asarray(xy, dtype=np.float64)
    r, t = len(blocks), len(xy)
    inside = np.stack([shapely.contains_xy(p, xy[:, 0], xy[:, 1]) for p in blocks.roadblocks])  # (R, T)
    arc = np.stack([shapely.line_locate_point(l, shapely.points(xy)) for l in blocks.baselines])  # (R, T)
    length = shapely.length(blocks.baselines)
    first = [np.asarray(l.coords[0]) for l in blocks.baselines]
    last = [np.asarray(l.coords[-1]) for l in blocks.baselines]
    out = np.zeros(t)
    cur, prev = 0, float(arc[0, 0])
    for k in range(1, t):
        if inside[cur, k]:
            out[k], prev = arc[cur, k] - prev, float(arc[cur, k])
            continue
        nxt, skipped, skipped_total = cur + 1, None, 0.0
        while nxt < r:
            if inside[nxt, k]:
                rest = length[cur] - prev
                into = arc[nxt, k] - _project(blocks.baselines[nxt], last[cur])
                out[k] = rest + into + skipped_total
                cur, prev = nxt, float(arc[nxt, k])
                break
            if nxt == r - 1:
                break
            start = last[skipped] if skipped is not None else last[cur]
            skipped = nxt
            nxt += 1
            skipped_total += _project(blocks.baselines[skipped], first[nxt]) - _project(
                blocks.baselines[skipped], start
            )
    return out


def progress_ratio(ego_total: float, expert_total: float, threshold_m: float) -> float:
    """The devkit's ratio (negative ego progress beyond -threshold gives 0)."""
    if ego_total < -threshold_m:
        return 0.0
    return min(1.0, max(ego_total, threshold_m) / max(expert_total, threshold_m))


def _progress(ctx) -> MetricValue:
    blocks = route_blocks(ctx.map_api, ctx.index, ctx.expert_route)
    if len(blocks) == 0:  # expert never on a lane (e.g. a car park): the devkit scores 1
        return MetricValue(1.0, False, {"ego_progress_m": 0.0, "expert_progress_m": 0.0})
    ego = float(per_frame_progress(blocks, ctx.ego.center_xy).sum())
    expert = float(per_frame_progress(blocks, ctx.trace.expert_center_xy).sum())
    ratio = progress_ratio(ego, expert, ctx.cfg.score_progress_threshold_m)
    return MetricValue(ratio, True, {"ego_progress_m": ego, "expert_progress_m": expert})


@register("ego_progress_along_expert_route")
def ego_progress_along_expert_route(ctx) -> MetricValue:
    return ctx.memo("progress", lambda: _progress(ctx))


@register("ego_is_making_progress")
def ego_is_making_progress(ctx) -> MetricValue:
    p = ctx.memo("progress", lambda: _progress(ctx))
    return MetricValue(float(p.score >= ctx.cfg.min_progress_ratio), p.valid, {"ratio": p.score})
