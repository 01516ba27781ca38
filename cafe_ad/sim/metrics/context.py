"""Per-scenario shared intermediates (lane assignment, collisions), computed once, lazily."""

from __future__ import annotations

from functools import cached_property

import numpy as np

from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.sim.metrics.config import MetricsConfig
from cafe_ad.sim.metrics.inputs import ScenarioTrace
from cafe_ad.sim.metrics.lanes import EgoLanes, LaneIndex, driven_route, ego_lanes, lane_index


class MetricContext:
    """One scenario's inputs plus the intermediates several metrics share."""

    def __init__(self, trace: ScenarioTrace, map_api: MapAPI, cfg: MetricsConfig):
        self.trace, self.map_api, self.cfg = trace, map_api, cfg
        self._memo: dict[str, object] = {}

    def memo(self, key: str, compute):
        """``compute()`` once per scenario (results one metric shares with another)."""
        if key not in self._memo:
            self._memo[key] = compute()
        return self._memo[key]

    @property
    def ego(self):
        return self.trace.ego

    @property
    def tracks(self):
        return self.trace.tracks

    @cached_property
    def index(self) -> LaneIndex:
        return lane_index(self.map_api)

    @cached_property
    def lanes(self) -> EgoLanes:
        ego = self.ego
        rear = np.stack([ego.x, ego.y], axis=-1)
        return ego_lanes(self.index, ego.center_xy, rear, ego.corners, self.cfg.route_proximal_connector_m)

    @cached_property
    def expert_route(self):
        return driven_route(self.index, self.trace.expert_center_xy, self.cfg.route_proximal_connector_m)

    @cached_property
    def collisions(self):
        from cafe_ad.sim.metrics.collisions import find_collisions

        ego = self.ego
        return find_collisions(ego, self.tracks, self.lanes.in_common_or_connected, self.cfg.collisions)
