"""speed_limit_compliance (weight 4), nuplan-devkit ``speed_limit_compliance.py`` (§2.7).

Per frame, overspeed = max(0, speed - limit) with the limit of the centre's lane, or on lane
connectors the max over the limits of the incoming and outgoing lanes of every candidate
connector; no lane or any missing limit counts 0. Score 1 without violation, else
max(0, 1 - sum(overspeed) * mean_dt / (max_overspeed * duration)).
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from cafe_ad.sim.metrics.lanes import RouteObjects
from cafe_ad.sim.metrics.registry import MetricValue, register


def frame_speed_limit(map_api, objs: RouteObjects) -> Optional[float]:
    """The devkit's speed limit of a frame's route objects (None: no lane or a missing limit)."""
    if not objs:
        return None
    first = map_api.lane_or_connector(objs[0])
    if not first.is_connector:
        return first.speed_limit_mps
    limits = [map_api.speed_limit(l) for c in objs for l in (*map_api.predecessors(c), *map_api.successors(c))]
    return None if not limits or any(v is None for v in limits) else max(limits)


def speed_limit_score(overspeed: np.ndarray, mean_dt_s: float, duration_s: float, max_overspeed_mps: float) -> float:
    if not np.any(overspeed > 0):
        return 1.0
    return float(max(0.0, 1.0 - overspeed.sum() * mean_dt_s / (max_overspeed_mps * duration_s)))


@register("speed_limit_compliance")
def speed_limit_compliance(ctx) -> MetricValue:
    limits = np.array(
        [np.nan if (v := frame_speed_limit(ctx.map_api, o)) is None else v for o in ctx.lanes.center_route]
    )
    over = np.where(np.isnan(limits), 0.0, np.maximum(0.0, ctx.ego.speed - np.nan_to_num(limits)))
    ego = ctx.ego
    score = speed_limit_score(over, ego.mean_dt_s, float(ego.time_s[-1]), ctx.cfg.max_overspeed_mps)
    return MetricValue(score, True, {"max_overspeed_mps": float(over.max()), "n_frames_over": float((over > 0).sum())})
