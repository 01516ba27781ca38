"""The two map questions the descriptors ask, vectorized over a whole ego path.

``RouteMap`` answers, for (T, 2) points: is each inside an intersection polygon, and which lane
connector centreline is nearest. Maps are loaded once per process and location (a worker reads
many logs of the same city).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Optional

import numpy as np
import shapely
from shapely import STRtree

from cafe_ad.nuplan.errors import NuPlanFormatError
from cafe_ad.nuplan.polygon_index import PolygonIndex

log = logging.getLogger(__name__)

NO_CONNECTOR = -1


@dataclass(frozen=True)
class RouteMap:
    """Spatial indexes of one location.

    Attributes:
        intersections: the intersection polygons.
        connector_ids: (C,) int64 lane_connectors fids, in the order of ``connectors``.
        connectors: STRtree over the connector centrelines (None when the map has none).
    """

    intersections: PolygonIndex
    connector_ids: np.ndarray
    connectors: Optional[STRtree]

    @staticmethod
    def from_map_api(api: "object") -> "RouteMap":
        paths = {int(c): api.baseline_path(c) for c in api.lane_connector_ids}
        ids = np.asarray(sorted(c for c, xy in paths.items() if len(xy) >= 2), np.int64)
        lines = [shapely.linestrings(paths[int(c)]) for c in ids]
        return RouteMap(api.intersection_index, ids, STRtree(np.asarray(lines, dtype=object)) if lines else None)

    def in_intersection(self, xy: np.ndarray) -> np.ndarray:
        """(T,) bool: each point lies in (or on the edge of) an intersection polygon."""
        return self.intersections.covered(xy)

    def nearest_connector(self, xy: np.ndarray) -> np.ndarray:
        """(T,) int64 fid of the lane connector whose centreline is nearest to each point."""
        if self.connectors is None or not len(xy):
            return np.full(len(xy), NO_CONNECTOR, np.int64)
        inp, hit = self.connectors.query_nearest(shapely.points(xy), all_matches=False)
        out = np.full(len(xy), NO_CONNECTOR, np.int64)
        out[inp] = self.connector_ids[hit]
        return out


def traversal_connectors(in_intersection: np.ndarray, xy: np.ndarray, route_map: RouteMap) -> np.ndarray:
    """(T,) int64: for every in-intersection pose, the connector of its traversal, else -1.

    A traversal is a run of consecutive in-intersection poses; its connector is the one nearest
    to the run's middle pose, where the sibling connectors that share the entry point have
    diverged.
    """
    inside = np.asarray(in_intersection, bool)
    out = np.full(len(inside), NO_CONNECTOR, np.int64)
    if not inside.any():
        return out
    edges = np.diff(np.r_[0, inside.astype(np.int8), 0])
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    mid = (starts + stops - 1) // 2
    conn = route_map.nearest_connector(xy[mid])
    out[inside] = np.repeat(conn, stops - starts)
    return out


@lru_cache(maxsize=8)
def route_map_for(maps_root: str, location: str, maps_version: str) -> Optional[RouteMap]:
    """The RouteMap of a location, or None (a warning logged once) when it cannot be loaded."""
    from cafe_ad.nuplan.map_io import load_map

    if not Path(maps_root).exists():
        log.warning("extract: no map root at %s: route descriptors are UNKNOWN/NaN", maps_root)
        return None
    try:
        return RouteMap.from_map_api(load_map(Path(maps_root), location, maps_version))
    except NuPlanFormatError as err:
        log.warning("extract: map of %s unavailable (%s): route descriptors are UNKNOWN/NaN", location, err)
        return None
