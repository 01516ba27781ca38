"""The learned planners' fallback when no reference line is found: follow the lane graph.

The model's decoder needs at least one reference line; where the feature builder finds none (the
ego is off the route, or no route lane starts within ``reference_line.start_radius_m``), the
planner still has to say where to go. Holding a straight line leaves the road at the first curve,
so the fallback drives the current speed along the lane graph instead:

- start lane: among the lanes / connectors holding the ego and the nearest one, the one whose
  heading at the ego's projection differs least from the ego's (and by less than
  ``max_heading_error_rad``);
- next lanes: at each lane end the successor on the route if there is one, else the straightest
  successor (smallest heading change), until the path reaches the distance the horizon needs or
  ``max_lanes`` lanes are chained (a dead end stops it: the poses then stay at the path's end);
- poses: the current pose, then the path's points at the ego's projection + v t.

Only where no lane is heading the ego's way does it hold a straight line (``straight_trajectory``).
"""

from __future__ import annotations

import numpy as np

from cafe_ad.geometry import wrap_angle
from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.sim.planners.path import PathArray, concat_baselines
from cafe_ad.sim.state import Trajectory


def straight_trajectory(ego, n_steps: int, dt_s: float) -> Trajectory:
    """Constant speed along the current heading (rear axle), n_steps + 1 poses."""
    t = np.arange(n_steps + 1) * dt_s
    v, h = max(float(ego.vx), 0.0), float(ego.heading)
    return Trajectory.from_arrays(
        t, float(ego.x) + v * t * np.cos(h), float(ego.y) + v * t * np.sin(h), np.full_like(t, h), np.full_like(t, v)
    )


def _heading_error(api: MapAPI, lane_id: str, xy: np.ndarray, heading: float) -> float:
    """|heading difference| of the lane's centreline at the projection of ``xy``, rad (inf if no line)."""
    centerline = api.lane_or_connector(lane_id).centerline
    if len(centerline) < 2:
        return np.inf
    path = PathArray.from_points(centerline)
    lane_heading = float(path.heading_at(path.project(xy[None])[0]))
    return abs(float(wrap_angle(lane_heading - heading)))


def start_lane(api: MapAPI, xy: np.ndarray, heading: float, max_heading_error_rad: float) -> str | None:
    """The lane or connector the fallback starts on (see the module docstring), None if none fits."""
    candidates = set(api.lanes_at(float(xy[0]), float(xy[1])))
    candidates.add(api.nearest_lane(float(xy[0]), float(xy[1]))[0])
    errors = {lid: _heading_error(api, lid, xy, heading) for lid in sorted(candidates)}
    best = min(errors, key=errors.get)
    return best if errors[best] < max_heading_error_rad else None


def _next_lane(api: MapAPI, lane_id: str, route_lane_ids: frozenset[str]) -> str | None:
    """The route successor if any, else the straightest one; None at a dead end."""
    successors = [s for s in api.successors(lane_id) if len(api.lane_or_connector(s).centerline) >= 2]
    if not successors:
        return None
    on_route = [s for s in successors if s in route_lane_ids]
    if on_route:
        return on_route[0]
    end = PathArray.from_points(api.lane_or_connector(lane_id).centerline).heading[-1]
    turn = [
        abs(float(wrap_angle(PathArray.from_points(api.lane_or_connector(s).centerline).heading[-1] - end)))
        for s in successors
    ]
    return successors[int(np.argmin(turn))]


def lane_graph_path(
    api: MapAPI,
    first_lane: str,
    route_lane_ids: frozenset[str],
    xy: np.ndarray,
    min_length_ahead_m: float,
    max_lanes: int,
) -> tuple[PathArray, float]:
    """The chained centrelines from ``first_lane`` and the ego's arc length on them (m)."""
    lanes = [first_lane]
    path = concat_baselines([api.lane_or_connector(first_lane).centerline])
    s0 = float(path.project(xy[None])[0])
    while path.length - s0 < min_length_ahead_m and len(lanes) < max_lanes:
        nxt = _next_lane(api, lanes[-1], route_lane_ids)
        if nxt is None or nxt in lanes:  # a dead end, or a loop back onto the chain
            break
        lanes.append(nxt)
        path = concat_baselines([api.lane_or_connector(lid).centerline for lid in lanes])
    return path, s0


def lane_follow_trajectory(
    api: MapAPI,
    ego,
    route_lane_ids: frozenset[str],
    n_steps: int,
    dt_s: float,
    max_heading_error_rad: float,
    max_lanes: int,
) -> Trajectory:
    """n_steps + 1 poses at the current speed along the lane graph (the module docstring's rule).

    Args:
        ego: the current ego state (rear axle x, y, heading, vx).
        route_lane_ids: lanes / connectors of the route (preferred at forks).
    """
    xy, heading = np.array([float(ego.x), float(ego.y)]), float(ego.heading)
    lane = start_lane(api, xy, heading, max_heading_error_rad)
    if lane is None:
        return straight_trajectory(ego, n_steps, dt_s)
    v = max(float(ego.vx), 0.0)
    t = np.arange(n_steps + 1) * dt_s
    path, s0 = lane_graph_path(api, lane, route_lane_ids, xy, v * t[-1], max_lanes)
    x, y, h = path.interpolate(s0 + v * t[1:])
    return Trajectory.from_arrays(
        t,
        np.concatenate([[xy[0]], x]),
        np.concatenate([[xy[1]], y]),
        np.concatenate([[heading], h]),
        np.full_like(t, v),
    )
