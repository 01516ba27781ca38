"""The scorers' map: lane / connector / car-park polygons in one STRtree, built once per map.

Per query point it answers which polygons hold it (``hits``), from which the scorer derives the
ego areas (tuplan ``EgoAreaIndex``): in multiple lanes, outside the drivable area, in oncoming
traffic (centre in no route lane), and the speed limit at the centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.nuplan.polygon_index import PolygonIndex


@dataclass(frozen=True)
class AreaHits:
    """Point-in-polygon pairs: point ``point[i]`` lies in polygon ``polygon[i]`` (sorted by point)."""

    point: np.ndarray
    polygon: np.ndarray


class DrivableIndex:
    """Lanes and connectors (with their speed limits and route flags) plus car parks.

    Attributes:
        ids: (G,) object str lane / connector ids ('' for car parks).
        is_lane: (G,) bool, lane or connector (car parks False).
        speed_limit: (G,) float64 m/s, NaN unknown / car park.
    """

    def __init__(self, api: MapAPI):
        lanes = [api.lane(i) for i in api.lane_ids] + [api.lane_connector(i) for i in api.lane_connector_ids]
        lanes = [l for l in lanes if l.polygon is not None]
        parks = list(api.carpark_areas().geometry)
        self.ids = np.array([l.id for l in lanes] + [""] * len(parks), dtype=object)
        self.is_lane = np.array([True] * len(lanes) + [False] * len(parks), dtype=bool)
        self.speed_limit = np.array(
            [np.nan if l.speed_limit_mps is None else l.speed_limit_mps for l in lanes] + [np.nan] * len(parks)
        )
        self._areas = PolygonIndex([l.polygon for l in lanes] + parks)
        self.geometry = self._areas.geometry
        self._api = api

    def route_mask(self, route_lane_ids: frozenset[str]) -> np.ndarray:
        """(G,) bool, the polygon is a lane / connector of the route."""
        return np.array([i in route_lane_ids for i in self.ids], dtype=bool)

    def hits(self, points: np.ndarray) -> AreaHits:
        """Polygons holding each of the (Q, 2) points (edges count as inside)."""
        return AreaHits(*self._areas.pairs(points))

    def in_intersection(self, points: np.ndarray) -> np.ndarray:
        """(Q,) bool, the point lies in an intersection polygon."""
        return self._api.in_intersection(points)
