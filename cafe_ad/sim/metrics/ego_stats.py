"""Informational ego statistics the devkit reports beside the scores (unscored metrics).

- ``ego_mean_speed`` (``EgoMeanSpeedStatistics``): mean |rear-axle velocity| over the frames, m/s;
- ``ego_lat_jerk`` (``EgoLatJerkStatistics``): max / min / mean / p90 of the lateral jerk, m/s³;
- ``ego_expert_l2_error`` (``EgoExpertL2ErrorStatistics``): per frame the distance between the
  ego's and the expert's box centres; max / mean / p90 (m);
- ``ego_expert_l2_error_with_yaw`` (``EgoExpertL2ErrorWithYawStatistics``): that distance plus
  ``heading_diff_weight`` x |wrapped heading difference|.

The ego's T frames are compared with the expert's first T (the devkit's ``compute_traj_errors``
accepts an expert one longer, as the history is).
"""

from __future__ import annotations

import numpy as np

from cafe_ad.geometry import wrap_angle
from cafe_ad.sim.metrics.comfort import lateral_jerk
from cafe_ad.sim.metrics.registry import MetricValue, register


def expert_errors(
    ego_xy: np.ndarray,
    ego_heading: np.ndarray,
    expert_xy: np.ndarray,
    expert_heading: np.ndarray,
    heading_weight: float,
) -> np.ndarray:
    """(T,) |ego centre - expert centre| + heading_weight |wrap(ego heading - expert heading)|,
    over the first T = len(ego_xy) expert frames (devkit ``compute_traj_errors``, discount 1)."""
    n = len(ego_xy)
    if len(expert_xy) < n:
        raise ValueError(f"expert has {len(expert_xy)} frames, the ego {n}")
    dist = np.hypot(*(ego_xy - expert_xy[:n]).T)
    if heading_weight == 0.0:
        return dist
    return dist + heading_weight * np.abs(wrap_angle(ego_heading - expert_heading[:n]))


def _stats(values: np.ndarray, kinds: tuple[str, ...]) -> dict[str, float]:
    """The devkit's time-series statistics (P90: np.percentile's linear 90th)."""
    funcs = {"max": np.max, "min": np.min, "mean": np.mean, "p90": lambda v: np.percentile(v, 90)}
    return {k: float(funcs[k](values)) for k in kinds}


@register("ego_mean_speed", scored=False)
def ego_mean_speed(ctx) -> MetricValue:
    return MetricValue(None, True, {"mean": float(np.mean(ctx.ego.speed))})


@register("ego_lat_jerk", scored=False)
def ego_lat_jerk(ctx) -> MetricValue:
    return MetricValue(None, True, _stats(lateral_jerk(ctx.ego, ctx.cfg.comfort), ("max", "min", "mean", "p90")))


def _l2(ctx, weight: float) -> MetricValue:
    t = ctx.trace
    err = expert_errors(ctx.ego.center_xy, ctx.ego.heading, t.expert_center_xy, t.expert_heading, weight)
    return MetricValue(None, True, _stats(err, ("max", "mean", "p90")))


@register("ego_expert_l2_error", scored=False)
def ego_expert_l2_error(ctx) -> MetricValue:
    return _l2(ctx, 0.0)


@register("ego_expert_l2_error_with_yaw", scored=False)
def ego_expert_l2_error_with_yaw(ctx) -> MetricValue:
    return _l2(ctx, ctx.cfg.expert_l2_heading_weight)
