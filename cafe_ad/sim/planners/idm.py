"""The devkit IDM planner (``planner/idm_planner.py``, ``abstract_idm_planner.py``).

- Path (first call only, never replanned): BFS over route lanes from the ego's lane
  (``route.bfs_route_plan``); the concatenated baselines; the box **centre** rides on it.
- v0: the first lane's speed limit (else ``target_velocity_mps``), never below the ego speed.
- Each call: occupancy = every tracked object within ``occupancy_radius_m`` of the ego centre
  (current poses, no prediction) + the polygons of RED route lane connectors; then 16 IDM steps
  of 0.5 s, each against the nearest occupancy entry touching the corridor ahead (path from the
  current progress to + v0 x 8 s, buffered by half the ego width, square caps, union footprint).
  Gap = polygon distance to the footprint; lead speed = |v| cos(relative heading) (0 for static
  objects and lights); with no lead, gap = path end - progress - L/2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from cafe_ad.idm import idm_step
from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.nuplan.vehicle import PACIFICA
from cafe_ad.sim.planner import Planner, PlannerInitialization, PlannerInput
from cafe_ad.sim.planners.boxes import box_polygon
from cafe_ad.sim.planners.config import IdmPlannerConfig
from cafe_ad.sim.planners.path import PathArray, concat_baselines
from cafe_ad.sim.planners.route import RouteLanes, bfs_route_plan, start_lane_devkit
from cafe_ad.sim.state import Observation, TrafficLightFrame, Trajectory


@dataclass(frozen=True)
class Occupancy:
    """What the IDM planner may stop for at one call.

    Attributes:
        polygons: (K,) shapely footprints (objects first, then red-light connector polygons).
        speed: (K,) float64 speed magnitude of agents (0 for static objects / lights).
        heading: (K,) float64 box heading (0 for lights). is_agent: (K,) bool.
    """

    polygons: np.ndarray
    speed: np.ndarray
    heading: np.ndarray
    is_agent: np.ndarray


def build_occupancy(obs: Observation, center_xy: np.ndarray, radius_m: float, red_polygons: list) -> Occupancy:
    """Objects within ``radius_m`` of the ego centre plus the red-light polygons."""
    near = np.hypot(obs.x - center_xy[0], obs.y - center_xy[1]) <= radius_m
    sel = obs.select(near)
    n_red = len(red_polygons)
    return Occupancy(
        polygons=np.concatenate([sel.polygons(), np.array(red_polygons, dtype=object)]),
        speed=np.concatenate([np.where(sel.is_agent, sel.speed, 0.0), np.zeros(n_red)]),
        heading=np.concatenate([sel.heading, np.zeros(n_red)]),
        is_agent=np.concatenate([sel.is_agent, np.zeros(n_red, dtype=bool)]),
    )


def red_route_polygons(api: MapAPI, lights: TrafficLightFrame, route_lanes: frozenset[str]) -> list:
    """Polygons of the RED lane connectors of the route (devkit ``_annotate_occupancy_map``)."""
    out = []
    for cid in sorted(lights.red):
        if cid in route_lanes:
            poly = api.lane_connector(cid).polygon
            if poly is not None:
                out.append(poly)
    return out


def _touches_any(parts: tuple, polygons: np.ndarray) -> np.ndarray:
    """(K,) bool: polygon k intersects the union of ``parts``. Equivalent-but-different: the
    devkit intersects the unioned corridor + footprint; a union intersects P iff one of its parts
    does, so the (costly) polygon union is skipped."""
    hit = shapely.intersects(parts[0], polygons)
    for part in parts[1:]:
        hit |= shapely.intersects(part, polygons)
    return hit


class IdmPlanner(Planner):
    """Follows the route's lane centres with an IDM speed profile; never changes lane."""

    name = "idm"

    def __init__(self, cfg: IdmPlannerConfig):
        self.cfg = cfg
        self._api: MapAPI | None = None
        self._route: RouteLanes | None = None
        self._path: PathArray | None = None
        self._v0 = cfg.target_velocity_mps
        self.route_found = False

    def initialize(self, init: PlannerInitialization) -> None:
        self._api = init.map_api
        self._route = RouteLanes.build(init.map_api, tuple(init.route_roadblock_ids))
        if len(self._route) == 0:
            raise ValueError("IDM planner: no route roadblock of the scenario is in the map")
        self._path = None

    @property
    def path(self) -> PathArray | None:
        return self._path

    def _plan(self, center_xy: np.ndarray, speed: float) -> None:
        lane, block = start_lane_devkit(self._api, self._route, center_xy)
        lanes, self.route_found = bfs_route_plan(self._api, self._route, lane, block)
        self._path = concat_baselines([self._api.baseline_path(l) for l in lanes])
        limit = self._api.speed_limit(lanes[0])
        self._v0 = max(speed, limit if limit is not None else self.cfg.target_velocity_mps)

    def compute_trajectory(self, inp: PlannerInput) -> Trajectory:
        ego, cfg = inp.ego_state, self.cfg
        cx, cy, ch = (float(a) for a in ego.center())
        v = float(ego.vx)  # centre longitudinal speed equals the rear-axle one
        if self._path is None:
            self._plan(np.array([cx, cy]), v)
        path = self._path
        occ = build_occupancy(
            inp.observation,
            np.array([cx, cy]),
            cfg.occupancy_radius_m,
            red_route_polygons(self._api, inp.traffic_lights, self._route.lane_ids),
        )
        progress = float(path.project(np.array([[cx, cy]]))[0])
        n, dt = cfg.num_samples, cfg.sample_interval_s
        look = self._v0 * n * dt
        footprint = ego.footprints()
        # Candidates: objects touching any corridor the unroll can build (the ego cannot outrun v0).
        big = path.corridor(progress, progress + 2.0 * look, PACIFICA.half_width)
        cand = np.nonzero(_touches_any((big, footprint), occ.polygons))[0] if len(occ.polygons) else np.zeros(0, int)
        prog = np.empty(n + 1)
        vel = np.empty(n + 1)
        prog[0], vel[0] = progress, v
        pose_heading = ch
        law = cfg.idm.law()
        for k in range(n):
            gap, lead_v = self._lead(path, occ, cand, prog[k], pose_heading, footprint, look)
            prog[k + 1], vel[k + 1], _ = idm_step(prog[k], vel[k], self._v0, gap, lead_v, dt, law)
            x, y, pose_heading = (float(a) for a in path.interpolate(np.array(prog[k + 1])))
            footprint = box_polygon(x, y, pose_heading, 0.5 * PACIFICA.length, PACIFICA.half_width)
        x, y, h = path.interpolate(prog[1:])
        d = PACIFICA.rear_axle_to_center
        rx = np.concatenate([[float(ego.x)], x - d * np.cos(h)])
        ry = np.concatenate([[float(ego.y)], y - d * np.sin(h)])
        rh = np.concatenate([[float(ego.heading)], h])
        return Trajectory.from_arrays(np.arange(n + 1) * dt, rx, ry, rh, vel)

    def _lead(
        self, path: PathArray, occ: Occupancy, cand: np.ndarray, progress: float, heading: float, footprint, look: float
    ) -> tuple[float, float]:
        """(gap m, lead speed m/s) for the ego at ``progress`` with box ``footprint``."""
        free_gap = path.length - progress - 0.5 * PACIFICA.length
        if len(cand) == 0:
            return free_gap, 0.0
        corridor = path.corridor(progress, progress + look, PACIFICA.half_width)
        hit = cand[_touches_any((corridor, footprint), occ.polygons[cand])]
        if len(hit) == 0:
            return free_gap, 0.0
        dist = shapely.distance(footprint, occ.polygons[hit])
        j = hit[int(np.argmin(dist))]
        lead_v = occ.speed[j] * np.cos(occ.heading[j] - heading) if occ.is_agent[j] else 0.0
        return float(dist.min()), float(lead_v)
