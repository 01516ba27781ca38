"""drivable_area_compliance (multiplier), nuplan-devkit ``drivable_area_compliance.py`` (§2.3).

A corner is outside when it is in no lane/connector and not in the drivable-area layers; an
outside corner is far when it is >= max_violation m from the ego centre's lanes (if the centre
has any) and >= max_violation m from the nearest drivable-area polygon. Score 0 if any corner is
ever far, else 1.
"""

from __future__ import annotations

import numpy as np
import shapely

from cafe_ad.sim.metrics.registry import MetricValue, register


def far_corners(
    outside: np.ndarray, dist_center_lanes: np.ndarray, dist_drivable: np.ndarray, max_violation_m: float
) -> np.ndarray:
    """(T, 4) bool far corners from (T, 4) outside mask and distances (inf = no such object)."""
    return outside & (dist_center_lanes >= max_violation_m) & (dist_drivable >= max_violation_m)


@register("drivable_area_compliance")
def drivable_area_compliance(ctx) -> MetricValue:
    corners = ctx.ego.corners  # (T, 4, 2)
    flat = corners.reshape(-1, 2)
    outside = (~ctx.lanes.corners_in_lane.reshape(-1)) & ~ctx.map_api.in_drivable_area(flat)
    dist_lane = np.full(len(flat), np.inf)
    dist_drv = np.full(len(flat), np.inf)
    idx = np.flatnonzero(outside)  # distances only where needed (rare)
    if len(idx):
        dist_drv[idx] = ctx.map_api.distance_to_drivable(flat[idx])
        for i in idx:
            objs = ctx.lanes.center_route[i // 4]
            if objs:
                geoms = np.array([ctx.index.geometry[o] for o in objs], dtype=object)
                dist_lane[i] = float(np.min(shapely.distance(geoms, shapely.Point(*flat[i]))))
    far = far_corners(outside, dist_lane, dist_drv, ctx.cfg.drivable_max_violation_m)
    worst = float(np.max(np.minimum(dist_lane, dist_drv)[outside], initial=0.0))
    return MetricValue(
        float(not far.any()),
        True,
        {"n_far_frames": float(far.reshape(-1, 4).any(1).sum()), "max_outside_distance_m": worst},
    )
