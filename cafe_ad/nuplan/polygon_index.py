"""Point-in-polygon queries over a fixed set of map geometries, the one way the project asks
"which lanes / areas hold these points".

The geometries are *prepared* once (GEOS builds an indexed point-in-area locator per polygon),
and a query runs the STRtree on bounding boxes, then the exact ``intersects`` test of each
candidate pair with the prepared polygon first. ``STRtree.query(points, predicate=...)``
prepares the query points instead, which is useless for points: each test then walks every
edge of the polygon. On map lanes (~130 vertices) this is ~4x faster, with the same answers
(edges count as inside, as with ``intersects``).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import shapely


class PolygonIndex:
    """Exact point queries against G geometries (polygons, or lines for points on them).

    Attributes:
        geometry: (G,) object array of shapely geometries, prepared in place.
        tree: STRtree over them (bounding boxes), for nearest-geometry queries too.
    """

    def __init__(self, geometry: Sequence[shapely.Geometry]):
        self.geometry = np.asarray(list(geometry), dtype=object)
        shapely.prepare(self.geometry)
        self.tree = shapely.STRtree(self.geometry)  # also for nearest queries

    def __len__(self) -> int:
        return len(self.geometry)

    def pairs(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(point, geometry) index pairs with point ``i`` in (or on) geometry ``j``, sorted by
        point then geometry; ``points`` is (Q, 2) float or a shapely point array."""
        pts = as_points(points)
        if not len(self.geometry) or not len(pts):
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        q, g = self.tree.query(pts)  # bounding-box candidates
        inside = shapely.intersects(self.geometry[g], pts[q])  # prepared side first
        q, g = q[inside], g[inside]
        order = np.lexsort((g, q))
        return q[order].astype(np.int64), g[order].astype(np.int64)

    def covered(self, points: np.ndarray) -> np.ndarray:
        """(Q,) bool: the point lies in (or on) at least one geometry."""
        pts = as_points(points)
        out = np.zeros(len(pts), dtype=bool)
        out[self.pairs(pts)[0]] = True
        return out


def as_points(points: np.ndarray) -> np.ndarray:
    """(Q, 2) coordinates (or an array of shapely points) -> (Q,) shapely points."""
    arr = np.asarray(points)
    if arr.dtype == object:
        return arr.reshape(-1)
    return shapely.points(np.asarray(arr, dtype=np.float64).reshape(-1, 2))
