"""One scenario page's data: the map around the scene and each planner's simulation, as small JSON.

Every coordinate is written as an integer, ``round((v - origin) * xy_scale)`` (origin = the first
ego position), headings as ``round(h * heading_scale)``: integers are the shortest JSON numbers.
Series over time (ego and agent poses, velocities) and the poses along each planned trajectory are
delta-encoded (``delta``: the first value, then differences to the previous non-null one), so a
smooth motion costs one or two digits a value. Tracks and traffic lights are written once per
distinct content (``tracks``, ``light_sets``) and referenced by each planner: under non-reactive
observation every planner sees the same logged agents, and under reactive observation far agents
mostly move alike. The player (``assets/player.js``) decodes and draws this and nothing else.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
import shapely

from cafe_ad.browse.config import BrowseConfig
from cafe_ad.constants import US_PER_S
from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.nuplan.map_layers import Layer
from cafe_ad.nuplan.schema import TrafficLightStatusType
from cafe_ad.nuplan.vehicle import PACIFICA, VehicleParameters
from cafe_ad.outputs import SCENARIO_TYPE
from cafe_ad.sim.history_store import StoredHistory

# one character per frame of a light's status, in TrafficLightStatusType order (player.js reads it)
LIGHT_CHARS = {
    TrafficLightStatusType.GREEN: "G",
    TrafficLightStatusType.YELLOW: "Y",
    TrafficLightStatusType.RED: "R",
    TrafficLightStatusType.UNKNOWN: "U",
}
NO_LIGHT = "-"  # the connector has no light entry at that frame


@dataclass(frozen=True)
class Quantizer:
    """Metres and radians -> the page's integers (see the module docstring)."""

    origin: tuple[float, float]
    xy_scale: int
    heading_scale: int

    def xs(self, x: np.ndarray) -> list:
        return _ints((np.asarray(x, np.float64) - self.origin[0]) * self.xy_scale)

    def ys(self, y: np.ndarray) -> list:
        return _ints((np.asarray(y, np.float64) - self.origin[1]) * self.xy_scale)

    def velocities(self, v: np.ndarray) -> list:
        """m/s components at the coordinates' resolution (no origin shift)."""
        return _ints(np.asarray(v, np.float64) * self.xy_scale)

    def headings(self, h: np.ndarray) -> list:
        return _ints(np.asarray(h, np.float64) * self.heading_scale)

    def line(self, xy: np.ndarray) -> list:
        """(N, 2) polyline -> flat [x0, y0, x1, y1, ...]."""
        xy = np.asarray(xy, np.float64).reshape(-1, 2)
        return [v for pair in zip(self.xs(xy[:, 0]), self.ys(xy[:, 1])) for v in pair]


def delta(values: list, trim: bool = False) -> list:
    """Delta encoding of a series with None gaps: each non-null value minus the previous non-null
    one (the first as is); None stays None. ``trim`` drops trailing zeros (a stopped or parked
    object), which the reader restores from the series' known length. ``player.js`` inverts it."""
    out, last = [], 0
    for v in values:
        out.append(None if v is None else v - last)
        last = last if v is None else v
    while trim and len(out) > 1 and out[-1] == 0:
        out.pop()
    return out


def delta_line(flat: list) -> list:
    """A flat [x0, y0, x1, y1, ...] polyline with x and y delta-encoded separately."""
    xs, ys = delta(flat[0::2]), delta(flat[1::2])
    return [v for pair in zip(xs, ys) for v in pair]


def _ints(a: np.ndarray) -> list:
    """Rounded integers, None where NaN."""
    a = np.asarray(a, np.float64)
    return [None if np.isnan(v) else int(v) for v in np.round(a)]


def scene_bounds(histories: Sequence[StoredHistory], margin_m: float) -> tuple[float, float, float, float]:
    """(xmin, ymin, xmax, ymax) of every planner's ego path and the expert's, plus ``margin_m``."""
    xs = np.concatenate([np.r_[h.ego_x, h.expert_x] for h in histories]).astype(np.float64)
    ys = np.concatenate([np.r_[h.ego_y, h.expert_y] for h in histories]).astype(np.float64)
    return (
        float(np.nanmin(xs) - margin_m),
        float(np.nanmin(ys) - margin_m),
        float(np.nanmax(xs) + margin_m),
        float(np.nanmax(ys) + margin_m),
    )


def _simplified(xy: np.ndarray, tol: float) -> np.ndarray:
    if len(xy) < 3 or tol <= 0:
        return xy
    return np.asarray(shapely.simplify(shapely.LineString(xy), tol).coords)


def map_layers(
    map_api: MapAPI, bounds: tuple[float, float, float, float], route: Sequence[str], q: Quantizer, tol: float
) -> tuple[dict, list[str]]:
    """The drawn map within ``bounds`` and the ids of the connectors drawn as light lanes.

    Returns ({"lanes": lane boundaries, "connectors": connector centerlines, "route": centerlines
    of lanes on the route, "crosswalks": crosswalk rings, "light_lanes": centerlines of connectors
    that carry a traffic light}, their ids in "light_lanes" order).
    """
    cx, cy = (bounds[0] + bounds[2]) / 2, (bounds[1] + bounds[3]) / 2
    radius = float(np.hypot(bounds[2] - bounds[0], bounds[3] - bounds[1]) / 2)
    hits = map_api.objects_within(cx, cy, radius, [Layer.LANES, Layer.LANE_CONNECTORS, Layer.CROSSWALKS])
    route = set(route)
    out = {"lanes": [], "connectors": [], "route": [], "crosswalks": [], "light_lanes": []}
    light_ids = []
    for lane_id in (*hits[Layer.LANES], *hits[Layer.LANE_CONNECTORS]):
        info = map_api.lane_or_connector(lane_id)
        center = _simplified(info.centerline, tol)
        if info.is_connector:
            out["connectors"].append(q.line(center))
            if map_api.has_traffic_lights(lane_id):
                out["light_lanes"].append(q.line(center))
                light_ids.append(lane_id)
        else:
            out["lanes"] += [
                q.line(_simplified(b, tol)) for b in (info.left_boundary, info.right_boundary) if len(b) > 1
            ]
        if info.roadblock_id in route and len(center) > 1:
            out["route"].append(q.line(center))
    crosswalks = map_api.crosswalks()
    wanted = set(hits[Layer.CROSSWALKS])
    for cid, geom in zip(crosswalks.ids, crosswalks.geometry):
        if str(cid) in wanted:
            ring = np.asarray(shapely.get_exterior_ring(geom).coords)[:, :2]
            out["crosswalks"].append(q.line(_simplified(ring, tol)))
    return out, light_ids


def _tracks(h: StoredHistory, frames: np.ndarray, bounds, q: Quantizer) -> list[dict]:
    """The tracks seen inside ``bounds`` at any drawn frame: category, size, first frame and
    per-frame pose and velocity from there to the last frame seen (None where not observed)."""
    valid = h.track_valid[frames]
    x, y = h.track_x[frames].astype(np.float64), h.track_y[frames].astype(np.float64)
    inside = valid & (x >= bounds[0]) & (x <= bounds[2]) & (y >= bounds[1]) & (y <= bounds[3])
    out = []
    for u in np.flatnonzero(inside.any(axis=0)):
        seen = np.flatnonzero(valid[:, u])
        first, last = int(seen[0]), int(seen[-1]) + 1
        cols = slice(first, last)
        out.append(
            {
                "c": int(h.track_category[u]),
                "l": round(float(np.nanmedian(h.track_length[frames][seen, u])), 1),
                "w": round(float(np.nanmedian(h.track_width[frames][seen, u])), 1),
                "f": first,
                "n": last - first,
                "x": delta(q.xs(x[cols, u]), True),
                "y": delta(q.ys(y[cols, u]), True),
                "h": delta(q.headings(h.track_heading[frames][cols, u]), True),
                "vx": delta(q.velocities(h.track_vx[frames][cols, u]), True),
                "vy": delta(q.velocities(h.track_vy[frames][cols, u]), True),
            }
        )
    return out


def _lights(h: StoredHistory, frames: np.ndarray, light_ids: Sequence[str]) -> dict[str, str]:
    """light-lane index -> one status character per drawn frame (only lanes that ever have one)."""
    pos = {f: i for i, f in enumerate(frames.tolist())}
    col = {c: i for i, c in enumerate(light_ids)}
    grid = np.full((len(light_ids), len(frames)), NO_LIGHT, dtype="<U1")
    for f, c, s in zip(h.light_frame.tolist(), h.light_connector.tolist(), h.light_status.tolist()):
        if f in pos and c in col:
            grid[col[c], pos[f]] = LIGHT_CHARS.get(
                TrafficLightStatusType(s), LIGHT_CHARS[TrafficLightStatusType.UNKNOWN]
            )
    return {str(i): "".join(row) for i, row in enumerate(grid) if (row != NO_LIGHT).any()}


def _planner(h: StoredHistory, frames: np.ndarray, q: Quantizer) -> dict:
    plans = [delta_line(q.line(np.stack([h.plan_x[f], h.plan_y[f]], axis=-1)[~np.isnan(h.plan_x[f])])) for f in frames]
    return {
        "n": len(frames),
        "x": delta(q.xs(h.ego_x[frames]), True),
        "y": delta(q.ys(h.ego_y[frames]), True),
        "h": delta(q.headings(h.ego_heading[frames]), True),
        "v": delta(q.velocities(h.ego_vx[frames]), True),
        "plan": plans,
    }


class Interned:
    """A table of distinct JSON values: ``add`` returns a value's index, appending it when new."""

    def __init__(self) -> None:
        self.values: list = []
        self._index: dict[str, int] = {}

    def add(self, value) -> int:
        text = json.dumps(value, sort_keys=True)
        if text not in self._index:
            self._index[text] = len(self.values)
            self.values.append(value)
        return self._index[text]


def build_scene(
    histories: dict[str, StoredHistory],
    map_api: MapAPI,
    cfg: BrowseConfig,
    breakdown: dict[str, dict],
    metric_names: Sequence[str],
    vehicle: VehicleParameters = PACIFICA,
    title: Optional[str] = None,
) -> dict:
    """The page data of one scenario: ``histories`` per planner (same scenario and observation),
    the metric ``breakdown`` per planner (``index.metric_breakdown``) and its ``metric_names``."""
    first = next(iter(histories.values()))
    q = Quantizer((float(first.ego_x[0]), float(first.ego_y[0])), cfg.xy_scale, cfg.heading_scale)
    bounds = scene_bounds(list(histories.values()), cfg.map_margin_m)
    layers, light_ids = map_layers(map_api, bounds, first.route_roadblock_ids.tolist(), q, cfg.map_simplify_m)
    tracks, light_sets, planners = Interned(), Interned(), {}
    for name, h in histories.items():
        frames = np.arange(0, len(h), cfg.frame_stride)
        entry = _planner(h, frames, q)
        entry["agents"] = [tracks.add(t) for t in _tracks(h, frames, bounds, q)]
        entry["lights"] = light_sets.add(_lights(h, frames, light_ids))
        entry["t"] = [round(float(t), 2) for t in (h.time_us[frames] - h.time_us[0]) / US_PER_S]
        planners[name] = entry
    n_expert = len(first.expert_x)
    return {
        "title": title or f"{first.scenario_type} {first.token}",
        "scenario": {
            "token": first.token,
            "log_name": first.log_name,
            SCENARIO_TYPE: first.scenario_type,
            "observation": first.observation_kind,
            "map_name": first.map_name,
        },
        "scale": {"xy": cfg.xy_scale, "heading": cfg.heading_scale},
        "view": q.xs([bounds[0], bounds[2]]) + q.ys([bounds[1], bounds[3]]),  # xmin, xmax, ymin, ymax
        "ego_size": [vehicle.length, vehicle.width, vehicle.rear_axle_to_center],
        "expert": {
            "x": delta(q.xs(first.expert_x), True),
            "y": delta(q.ys(first.expert_y), True),
            "h": delta(q.headings(first.expert_heading), True),
            "stride": cfg.frame_stride,
            "frames": n_expert,
        },
        "map": layers,
        "planners": planners,
        "tracks": tracks.values,
        "light_sets": light_sets.values,
        "metrics": {"names": list(metric_names), "by_planner": breakdown, "expert": cfg.expert_planner},
        "defaults": {"second": cfg.second_planner},
        "canvas_px": cfg.canvas_px,
    }
