"""The scorers' world: objects over future times and the red lights (tuplan ``PDMObservation``).

``Forecast`` is struct-of-arrays over K maps x N objects. PDM-Closed builds it with
``constant_velocity_forecast``; the hybrid planner fills the agents' rows from the model's
predictions (``hybrid.py``). Red lights are map polygons, static over time.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely

from cafe_ad.geometry import box_corners, boxes_overlap, corner_polygons
from cafe_ad.nuplan.schema import TrackedObjectType
from cafe_ad.sim.planners.config import ForecastConfig
from cafe_ad.sim.state import Observation


@dataclass(frozen=True)
class Forecast:
    """N objects at K map times.

    Attributes:
        time_s: (K,) float64 map times from now (0, interval, ..., horizon).
        x, y, heading: (K, N) float64 box centre pose, global.
        vx, vy: (K, N) float64 velocity, global m/s (0 for static objects).
        length, width: (N,) float64 box size, m.
        is_agent: (N,) bool, vehicle / pedestrian / bicycle (the rest are static objects).
        token: (N,) object track tokens.
        red_light_polygons: (R,) shapely polygons of RED lane connectors on the route.
    """

    time_s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    length: np.ndarray
    width: np.ndarray
    is_agent: np.ndarray
    token: np.ndarray
    red_light_polygons: np.ndarray

    @property
    def num_objects(self) -> int:
        return int(self.length.shape[0])

    @property
    def interval_s(self) -> float:
        return float(self.time_s[1] - self.time_s[0]) if len(self.time_s) > 1 else 1.0

    def map_index(self, step: np.ndarray, dt_s: float) -> np.ndarray:
        """Map used at simulation step ``step`` of ``dt_s`` (floor, clamped to the last map)."""
        idx = np.floor(np.asarray(step) * dt_s / self.interval_s + 1e-9).astype(np.int64)
        return np.clip(idx, 0, len(self.time_s) - 1)

    def corners(self) -> np.ndarray:
        """(K, N, 4, 2) box corners (``Corner`` order); computed once (the scorer asks for them
        at every look-ahead offset)."""
        return self._corners

    @cached_property
    def _corners(self) -> np.ndarray:
        half = 0.5 * self.length
        corners = box_corners(self.x, self.y, self.heading, half, half, 0.5 * self.width)
        corners.flags.writeable = False  # shared by every caller
        return corners

    def polygons(self) -> np.ndarray:
        """(K, N) shapely boxes."""
        return corner_polygons(self.corners())

    @property
    def speed(self) -> np.ndarray:
        return np.hypot(self.vx, self.vy)

    def without(self, drop: np.ndarray) -> "Forecast":
        """The forecast without the objects where ``drop`` (N,) is True."""
        keep = ~np.asarray(drop, dtype=bool)
        return Forecast(
            self.time_s,
            self.x[:, keep],
            self.y[:, keep],
            self.heading[:, keep],
            self.vx[:, keep],
            self.vy[:, keep],
            self.length[keep],
            self.width[keep],
            self.is_agent[keep],
            self.token[keep],
            self.red_light_polygons,
        )


_GROUPS = (
    ((TrackedObjectType.VEHICLE,), "max_vehicles"),
    ((TrackedObjectType.PEDESTRIAN,), "max_pedestrians"),
    ((TrackedObjectType.BICYCLE,), "max_bicycles"),
    (
        (
            TrackedObjectType.TRAFFIC_CONE,
            TrackedObjectType.BARRIER,
            TrackedObjectType.CZONE_SIGN,
            TrackedObjectType.GENERIC_OBJECT,
        ),
        "max_static",
    ),
)


def select_objects(obs: Observation, center_xy: np.ndarray, cfg: ForecastConfig) -> np.ndarray:
    """Indices of the objects within ``radius_m``, at most the cap of each group, nearest first
    (ties by index); returned sorted so the order does not depend on the caps."""
    dist = np.hypot(obs.x - center_xy[0], obs.y - center_xy[1])
    out = []
    for types, cap in _GROUPS:
        idx = np.nonzero(obs.of_type(*types) & (dist <= cfg.radius_m))[0]
        order = np.lexsort((idx, dist[idx]))[: getattr(cfg, cap)]
        out.append(idx[order])
    return np.sort(np.concatenate(out)).astype(np.int64)


def constant_velocity_forecast(
    obs: Observation, center_xy: np.ndarray, red_light_polygons: list, cfg: ForecastConfig
) -> Forecast:
    """Agents move at |v| along their box heading (backwards if the velocity points backwards);
    static objects stay put. Maps every ``map_interval_s`` up to ``horizon_s``."""
    sel = obs.select(select_objects(obs, center_xy, cfg))
    n_maps = int(round(cfg.horizon_s / cfg.map_interval_s)) + 1
    t = np.arange(n_maps) * cfg.map_interval_s
    agent = sel.is_agent
    speed = np.where(agent, sel.speed, 0.0)
    forward = np.cos(sel.heading) * sel.vx + np.sin(sel.heading) * sel.vy >= 0.0
    sign = np.where(forward, 1.0, -1.0)
    vx = sign * speed * np.cos(sel.heading)
    vy = sign * speed * np.sin(sel.heading)
    x = sel.x[None] + t[:, None] * vx[None]
    y = sel.y[None] + t[:, None] * vy[None]
    k = (n_maps, len(sel))
    return Forecast(
        time_s=t,
        x=x,
        y=y,
        heading=np.broadcast_to(sel.heading, k).copy(),
        vx=np.broadcast_to(vx, k).copy(),
        vy=np.broadcast_to(vy, k).copy(),
        length=sel.length.copy(),
        width=sel.width.copy(),
        is_agent=agent.copy(),
        token=sel.track_token.copy(),
        red_light_polygons=np.array(red_light_polygons, dtype=object).reshape(-1),
    )


def initially_collided(forecast: Forecast, ego_corners: np.ndarray) -> np.ndarray:
    """(N,) bool: objects the ego box (4, 2) already overlaps at t = 0 (ignored from then on)."""
    if forecast.num_objects == 0:
        return np.zeros(0, dtype=bool)
    return boxes_overlap(ego_corners[None], forecast.corners()[0])


def red_lights_containing(polygons: np.ndarray, ego_polygon) -> np.ndarray:
    """(R,) bool: red-light polygons the ego box lies fully inside (tuplan drops them)."""
    if len(polygons) == 0:
        return np.zeros(0, dtype=bool)
    return shapely.contains(polygons, ego_polygon)
