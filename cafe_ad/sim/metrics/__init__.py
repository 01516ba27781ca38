"""nuPlan closed-loop metrics (CLS-NR / CLS-R) on plain arrays.

``compute_metrics(trace, map_api, cfg)`` evaluates every registered metric on one scenario;
``aggregate`` turns metric scores into the CLS score. One module per metric concern; each
registers its metrics by name (``registry.register``), and an unknown or duplicate name fails.
"""

from __future__ import annotations

from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.sim.metrics import (  # noqa: F401  (registration)
    collisions,
    comfort,
    direction,
    drivable,
    ego_stats,
    lane_change,
    open_loop,
    progress,
    speed_limit,
    ttc,
)
from cafe_ad.sim.metrics.config import MetricsConfig
from cafe_ad.sim.metrics.context import MetricContext
from cafe_ad.sim.metrics.inputs import EgoTrace, ScenarioTrace, TrackFrames
from cafe_ad.sim.metrics.registry import MetricSpec, MetricValue, get_metric, metric_names, register

__all__ = [
    "EgoTrace",
    "MetricContext",
    "MetricSpec",
    "MetricValue",
    "MetricsConfig",
    "ScenarioTrace",
    "TrackFrames",
    "compute_metrics",
    "get_metric",
    "metric_names",
    "register",
]


def compute_metrics(
    trace: ScenarioTrace, map_api: MapAPI, cfg: MetricsConfig, names: tuple[str, ...] | None = None
) -> dict[str, MetricValue]:
    """Every registered metric (or ``names``) on one scenario, in registration order."""
    ctx = MetricContext(trace, map_api, cfg)
    return {n: get_metric(n).compute(ctx) for n in (names or metric_names())}
