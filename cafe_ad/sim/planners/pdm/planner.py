"""PDM-Closed (tuplan_garage ``PDMClosedPlanner``), closed-loop reference §5.

Per call: constant-velocity forecast -> 15 IDM proposals on the centreline and its offsets ->
batch LQR + bicycle simulation over 4 s -> scoring -> argmax; an emergency brake, or the chosen
proposal's IDM states re-unrolled to 8 s. The centreline is computed at the first call and kept.
"""

from __future__ import annotations

import numpy as np

from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.sim.controller import TwoStageController
from cafe_ad.sim.planner import Planner, PlannerInitialization, PlannerInput
from cafe_ad.sim.planners.config import PdmConfig
from cafe_ad.sim.planners.idm import red_route_polygons
from cafe_ad.sim.planners.path import PathArray
from cafe_ad.sim.planners.pdm.centerline import pdm_centerline
from cafe_ad.sim.planners.pdm.emergency import pdm_brake_needed, pdm_brake_trajectory
from cafe_ad.sim.planners.pdm.forecast import (
    Forecast,
    constant_velocity_forecast,
    initially_collided,
    red_lights_containing,
)
from cafe_ad.sim.planners.pdm.map_index import DrivableIndex
from cafe_ad.sim.planners.pdm.proposals import ProposalSet, extend_proposal, generate_proposals
from cafe_ad.sim.planners.pdm.scorer import ScoreResult, score_proposals
from cafe_ad.sim.planners.route import RouteLanes
from cafe_ad.sim.state import EgoStateArray, Trajectory

_INDEX_CACHE: dict[int, tuple[MapAPI, DrivableIndex]] = {}


def drivable_index(api: MapAPI) -> DrivableIndex:
    """One ``DrivableIndex`` per live MapAPI object (built once, reused by every scenario)."""
    hit = _INDEX_CACHE.get(id(api))
    if hit is None or hit[0] is not api:
        hit = (api, DrivableIndex(api))
        _INDEX_CACHE[id(api)] = hit
    return hit[1]


def lane_speed_limit(
    api: MapAPI, index: DrivableIndex, rear_xy: np.ndarray, route_lanes: frozenset[str], fallback: float
) -> float:
    """Speed limit of the lane under the rear axle (route lanes first), else ``fallback``."""
    hits = index.hits(rear_xy[None])
    ids = [index.ids[g] for g in hits.polygon if index.is_lane[g]]
    ids = sorted(ids, key=lambda i: (i not in route_lanes, int(i)))
    for lid in ids:
        limit = api.speed_limit(lid)
        if limit is not None:
            return float(limit)
    return fallback


def prepare_forecast(forecast: Forecast, ego: EgoStateArray) -> Forecast:
    """Drop objects ego overlaps now and red lights ego is fully inside (tuplan's "collided")."""
    drop = initially_collided(forecast, ego.corners())
    lights = forecast.red_light_polygons
    inside = red_lights_containing(lights, ego.footprints())
    out = forecast.without(drop)
    return Forecast(
        out.time_s,
        out.x,
        out.y,
        out.heading,
        out.vx,
        out.vy,
        out.length,
        out.width,
        out.is_agent,
        out.token,
        lights[~inside],
    )


class PdmClosedPlanner(Planner):
    """PDM-Closed. ``last_scores`` / ``last_proposals`` / ``emergency_brakes`` are kept for tests
    and diagnostics."""

    name = "pdm_closed"

    def __init__(self, cfg: PdmConfig, controller: TwoStageController):
        self.cfg, self.controller = cfg, controller
        self._api: MapAPI | None = None
        self._route: RouteLanes | None = None
        self._centerline: PathArray | None = None
        self._index: DrivableIndex | None = None
        self._route_mask: np.ndarray | None = None
        self.last_scores: ScoreResult | None = None
        self.last_proposals: ProposalSet | None = None
        self.emergency_brakes = 0
        self.no_centerline_calls = 0

    def initialize(self, init: PlannerInitialization) -> None:
        self._api = init.map_api
        self._route = RouteLanes.build(init.map_api, tuple(init.route_roadblock_ids))
        self._index = drivable_index(init.map_api)
        self._route_mask = self._index.route_mask(self._route.lane_ids)
        self._centerline = None

    @property
    def centerline(self) -> PathArray | None:
        return self._centerline

    def compute_trajectory(self, inp: PlannerInput) -> Trajectory:
        ego, cfg = inp.ego_state, self.cfg
        rear = np.array([float(ego.x), float(ego.y)])
        if self._centerline is None and len(self._route):
            self._centerline, _ = pdm_centerline(
                self._api, self._route, rear, float(ego.heading), cfg.lookahead_roadblocks
            )
        if self._centerline is None:  # no route lane at all: stand still (counted)
            self.no_centerline_calls += 1
            return pdm_brake_trajectory(ego, cfg.output_steps, cfg.dt_s, cfg.emergency)
        cx, cy, _ = ego.center()
        red = red_route_polygons(self._api, inp.traffic_lights, self._route.lane_ids)
        forecast = prepare_forecast(
            constant_velocity_forecast(inp.observation, np.array([float(cx), float(cy)]), red, cfg.forecast), ego
        )
        limit = lane_speed_limit(self._api, self._index, rear, self._route.lane_ids, cfg.fallback_speed_limit_mps)
        props, leads = generate_proposals(self._centerline, rear, float(ego.vx), limit, forecast, cfg)
        states = self.controller.simulate(ego, props.time_s, props.x, props.y, props.heading, cfg.proposal_steps)
        scores = score_proposals(
            states, forecast, self._index, self._route_mask, self._centerline, cfg.dt_s, cfg.scorer
        )
        self.last_scores, self.last_proposals = scores, props
        best = int(np.argmax(scores.score))
        if pdm_brake_needed(float(scores.collision_time_s[best]), float(ego.speed), cfg.emergency):
            self.emergency_brakes += 1
            return pdm_brake_trajectory(ego, cfg.output_steps, cfg.dt_s, cfg.emergency)
        t, x, y, h, v = extend_proposal(props, best, leads, forecast, cfg)
        return Trajectory.from_arrays(t, x, y, h, v)
