"""What the planner sees each iteration: the log (CLS-NR) or the devkit's IDM agents (CLS-R).

Non-reactive (devkit ``TracksObservation``): the logged boxes of all 7 types at each iteration.

Reactive (devkit ``IDMAgents`` + ``IDMAgentManager`` + ``IDMAgent``, closed-loop reference §3):
- only the VEHICLE tracks of iteration 0 become agents: each is snapped onto the baseline of the
  lane holding its centre (inside an intersection: the connector whose heading is closest), and
  dropped when no lane is found or the snapped box overlaps the ego, an open-loop object or an
  agent placed before it; vehicles appearing later are never spawned;
- ``open_loop_types`` (pedestrians and static objects) are replayed from the log; bicycles are in
  neither group, so they disappear;
- each step, agents (in spawn order) extend their route (<= ``max_route_len`` edges, least start
  curvature, traffic-light rules), find the nearest occupancy entry (ego, other agents'
  projected footprints, open-loop boxes, stop lines of RED connectors on their route) that
  intersects their path-to-go buffered by half their width, and take one forward-Euler IDM step;
- agents farther than ``radius_m`` from the ego centre are removed for good.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Optional

import numpy as np
import shapely

from cafe_ad.geometry import box_corners, corner_polygons
from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.nuplan.map_layers import Layer
from cafe_ad.nuplan.schema import CATEGORY_TYPES, TrackedObjectType
from cafe_ad.sim.config import IDMAgentsConfig
from cafe_ad.sim.idm_path import IDMAgent, Path2D
from cafe_ad.sim.scenario import SimScenario
from cafe_ad.sim.state import EgoStateArray, Observation, TrafficLightFrame

EGO_KEY = "ego"  # occupancy keys, as the devkit's ("ego", "stop_line_<id>", track tokens)
STOP_LINE_PREFIX = "stop_line_"


class ObservationModel(ABC):
    """Stateful source of the per-iteration observation."""

    kind: str

    @abstractmethod
    def observation(self) -> Observation:
        """The observation at the current iteration."""

    @abstractmethod
    def update(self, iteration: int, next_iteration: int, ego: EgoStateArray, dt_s: float) -> None:
        """Advance to ``next_iteration``; ``ego`` is the ego state at ``iteration`` (0-d)."""


class LogObservation(ObservationModel):
    """CLS-NR: replay the logged tracked objects."""

    kind = "nonreactive"

    def __init__(self, scenario: SimScenario):
        self._frames = scenario.observations
        self._index = 0

    def observation(self) -> Observation:
        return self._frames[self._index]

    def update(self, iteration: int, next_iteration: int, ego: EgoStateArray, dt_s: float) -> None:
        self._index = next_iteration


class _Occupancy:
    """Insertion-ordered id -> polygon map with the two queries the IDM manager needs."""

    def __init__(self) -> None:
        self.geoms: dict[str, shapely.Geometry] = {}

    def set(self, key: str, geom: shapely.Geometry) -> None:
        self.geoms[key] = geom

    def remove(self, keys) -> None:
        for k in keys:
            self.geoms.pop(k, None)

    def nearest_intersecting(self, query: shapely.Geometry, own: str) -> Optional[tuple[str, float]]:
        """(id, distance from ``own``'s geometry) of the nearest entry other than ``own`` that
        intersects ``query``; None when there is none. Ties go to the earliest inserted."""
        keys = list(self.geoms)
        geoms = np.array([self.geoms[k] for k in keys], dtype=object)
        hit = shapely.intersects(geoms, query)
        hit[keys.index(own)] = False
        if not hit.any():
            return None
        idx = np.flatnonzero(hit)
        dist = shapely.distance(self.geoms[own], geoms[idx])
        k = int(np.argmin(dist))
        return keys[idx[k]], float(dist[k])


def _starting_segment(map_api: MapAPI, x: float, y: float, heading: float) -> Optional[str]:
    """Lane (or, in an intersection, connector) holding the point with the closest heading
    (devkit ``get_starting_segment``; its heading difference is not wrapped, kept as is)."""
    here = map_api.lanes_at(x, y)
    lanes = [i for i in here if not map_api.lane_or_connector(i).is_connector]
    if not lanes:
        in_intersection = map_api.objects_within(x, y, 0.0, [Layer.INTERSECTIONS])[Layer.INTERSECTIONS]
        lanes = [i for i in here if map_api.lane_or_connector(i).is_connector] if in_intersection else []
    best, best_diff = None, np.inf
    for lane_id in lanes:
        path = Path2D(map_api.baseline_path(lane_id))
        if path.length <= 0:
            continue
        _, _, h = path.pose_at(path.project(x, y))
        diff = abs(h - heading)
        if diff < best_diff:
            best, best_diff = lane_id, diff
    return best


class IDMObservation(ObservationModel):
    """CLS-R: the devkit's IDM agents plus the replayed open-loop objects."""

    kind = "reactive"

    def __init__(self, scenario: SimScenario, cfg: IDMAgentsConfig):
        self._scenario, self._cfg, self._map = scenario, cfg, scenario.map_api
        self._open_types = [int(CATEGORY_TYPES[n]) for n in cfg.open_loop_types]
        self._index = 0
        self._open_cache: tuple[int, Optional[Observation]] = (-1, None)
        self._occupancy = _Occupancy()
        self.agents: dict[str, IDMAgent] = {}
        self._spawn(scenario.observations[0], scenario.expert[0])

    def _open_loop(self, index: int) -> Observation:
        """The replayed objects of frame ``index`` (kept for the observation of the same frame)."""
        if self._open_cache[0] != index:
            obs = self._scenario.observations[index]
            self._open_cache = (index, obs.select(np.isin(obs.category, self._open_types)))
        return self._open_cache[1]

    def _spawn(self, obs: Observation, ego: EgoStateArray) -> None:
        cfg, occ = self._cfg, self._occupancy
        statics = self._open_loop(0)
        for tok, poly in zip(statics.track_token.tolist(), statics.polygons()):
            occ.set(tok, poly)
        occ.set(EGO_KEY, ego.footprints())
        target = cfg.target_velocity_mps
        vehicles = np.flatnonzero(obs.category == int(TrackedObjectType.VEHICLE))
        for k in vehicles.tolist():
            tok = str(obs.track_token[k])
            if tok in self.agents:
                continue
            lane_id = _starting_segment(self._map, obs.x[k], obs.y[k], obs.heading[k])
            if lane_id is None:
                continue
            path = Path2D(self._map.baseline_path(lane_id))
            progress = path.project(obs.x[k], obs.y[k])
            px, py, ph = path.pose_at(progress)
            box = corner_polygons(box_corners(px, py, ph, 0.5 * obs.length[k], 0.5 * obs.length[k], 0.5 * obs.width[k]))
            others = [g for key, g in occ.geoms.items()]
            if others and shapely.intersects(np.array(others, dtype=object), box).any():
                continue
            occ.set(tok, box)
            speed = float(np.hypot(obs.vx[k], obs.vy[k]))
            if not np.isfinite(speed):
                speed = float(ego.speed)
            # devkit quirk: `target_velocity = route.speed_limit_mps or target_velocity` reuses the
            # previous agent's value when this lane has no limit
            target = self._map.speed_limit(lane_id) or target
            self.agents[tok] = IDMAgent(
                tok,
                [lane_id],
                path,
                progress,
                speed,
                target,
                float(obs.length[k]),
                float(obs.width[k]),
                float(obs.height[k]),
                cfg,
            )
        occ.remove([EGO_KEY] + statics.track_token.tolist())
        for tok, agent in self.agents.items():
            occ.set(tok, agent.polygon())

    # -- stepping ------------------------------------------------------------------------------
    def _allowed(self, lights: TrafficLightFrame):
        green, red = lights.green, lights.red

        def allowed(edge_id: str) -> bool:
            info = self._map.lane_or_connector(edge_id)
            if info.is_connector and info.has_traffic_lights:
                return edge_id in green
            return edge_id not in red

        return allowed

    def update(self, iteration: int, next_iteration: int, ego: EgoStateArray, dt_s: float) -> None:
        lights = self._scenario.traffic_lights[next_iteration]
        occ = self._occupancy
        occ.set(EGO_KEY, ego.footprints())
        open_loop = self._open_loop(next_iteration)
        open_keys = open_loop.track_token.tolist()
        for tok, poly in zip(open_keys, open_loop.polygons()):
            occ.set(tok, poly)
        self._drop_far(ego)
        allowed, red = self._allowed(lights), lights.red
        ego_speed, ego_heading = float(ego.speed), float(ego.heading)
        for tok, agent in self.agents.items():
            agent.plan_route(self._map, allowed)
            stop_keys = []
            for lc in sorted(set(agent.route) & red):  # stop lines of RED connectors on its route
                for sl in self._map.lane_connector(lc).stop_line_ids:
                    key = STOP_LINE_PREFIX + sl
                    if key not in occ.geoms:
                        occ.set(key, self._map.stop_line(sl).polygon)
                        stop_keys.append(key)
            corridor = agent.path_to_go_line().buffer(0.5 * agent.width, cap_style="flat")
            found = occ.nearest_intersecting(corridor, tok)
            _, _, heading = agent.pose()
            if found is None:  # free road: the end of the path, less half the agent's length
                gap, lead_v, length_rear = agent.progress_to_go(), 0.0, 0.5 * agent.length
            else:
                key, gap = found
                if key == EGO_KEY:
                    speed, rel = ego_speed, ego_heading - heading
                elif key in self.agents:
                    speed, rel = self.agents[key].velocity, self.agents[key].pose()[2] - heading
                else:  # stop line or open-loop object
                    speed, rel = 0.0, 0.0
                lead_v, length_rear = speed * np.cos(rel), 0.0  # the polygon distance already has the sizes
            agent.step(gap, lead_v, length_rear, dt_s)
            occ.set(tok, agent.projected_footprint())
            occ.remove(stop_keys)
        occ.remove(open_keys)
        self._index = next_iteration

    def _drop_far(self, ego: EgoStateArray) -> None:
        if not self.agents:
            return
        cx, cy, _ = ego.center()
        far = [t for t, a in self.agents.items() if np.hypot(a.pose()[0] - cx, a.pose()[1] - cy) > self._cfg.radius_m]
        self._occupancy.remove(far)
        for t in far:
            del self.agents[t]

    def observation(self) -> Observation:
        time_us = int(self._scenario.time_us[self._index])
        agents = list(self.agents.values())
        poses = np.array([a.pose() for a in agents]).reshape(-1, 3)
        v = np.array([a.velocity for a in agents], dtype=np.float64)
        size = np.array([(a.length, a.width, a.height) for a in agents], dtype=np.float64).reshape(-1, 3)
        own = Observation(
            time_us,
            np.array([a.token for a in agents], dtype=object),
            np.full(len(agents), int(TrackedObjectType.VEHICLE), dtype=np.int8),
            poses[:, 0],
            poses[:, 1],
            poses[:, 2],
            size[:, 0],
            size[:, 1],
            size[:, 2],
            v * np.cos(poses[:, 2]),
            v * np.sin(poses[:, 2]),
        )
        rest = self._open_loop(self._index)
        return Observation(
            time_us,
            *(
                np.concatenate([getattr(own, f), getattr(rest, f)])
                for f in ("track_token", "category", "x", "y", "heading", "length", "width", "height", "vx", "vy")
            ),
        )


def make_observation_model(kind: str, scenario: SimScenario, cfg: IDMAgentsConfig) -> ObservationModel:
    """'nonreactive' -> LogObservation, 'reactive' -> IDMObservation."""
    if kind == LogObservation.kind:
        return LogObservation(scenario)
    if kind == IDMObservation.kind:
        return IDMObservation(scenario, cfg)
    raise ValueError(f"unknown observation kind {kind!r} (expected 'nonreactive' or 'reactive')")
