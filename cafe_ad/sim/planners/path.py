"""A planar path with arc length: the IDM planner's route and PDM's centreline and its offsets.

Everything is vectorized numpy over query arrays; the shapely LineString (for projections and
corridors) is built once per path.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely

from cafe_ad.geometry import wrap_angle

_MIN_SEGMENT_M = 1e-6  # consecutive vertices closer than this are merged (joined baselines repeat ends)


@dataclass(frozen=True)
class PathArray:
    """A polyline in global coordinates.

    Attributes:
        xy: (N, 2) float64 vertices, N >= 2, no repeated vertices.
        s: (N,) float64 cumulative arc length from the first vertex, m.
        heading: (N,) float64 heading of the segment leaving each vertex (last repeats), rad.
    """

    xy: np.ndarray
    s: np.ndarray
    heading: np.ndarray

    @classmethod
    def from_points(cls, points: np.ndarray) -> "PathArray":
        """Build from (N, 2) points; repeated vertices are dropped. Raises ValueError below 2."""
        xy = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if len(xy) == 0:
            raise ValueError("a path needs at least 2 distinct points, got 0")
        step = np.linalg.norm(np.diff(xy, axis=0), axis=1)
        keep = np.concatenate([[True], step > _MIN_SEGMENT_M])
        xy = xy[keep]
        if len(xy) < 2:
            raise ValueError("a path needs at least 2 distinct points")
        d = np.diff(xy, axis=0)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(d, axis=1))])
        seg_heading = np.arctan2(d[:, 1], d[:, 0])
        return cls(xy, s, np.concatenate([seg_heading, seg_heading[-1:]]))

    @property
    def length(self) -> float:
        return float(self.s[-1])

    @cached_property
    def line(self) -> shapely.LineString:
        return shapely.LineString(self.xy)

    def interpolate(self, progress: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, y, heading) at arc lengths ``progress`` (any shape; clamped to the path)."""
        # np.minimum / np.maximum instead of np.clip: the same values, without clip's Python overhead
        p = np.minimum(np.maximum(np.asarray(progress, dtype=np.float64), 0.0), self.length)
        seg = np.minimum(np.maximum(np.searchsorted(self.s, p, side="right") - 1, 0), len(self.s) - 2)
        s0 = self.s[seg]
        t = (p - s0) / (self.s[seg + 1] - s0)
        x0, y0 = self._x[seg], self._y[seg]
        x, y = x0 + t * (self._x[seg + 1] - x0), y0 + t * (self._y[seg + 1] - y0)
        if p.ndim == 0:  # 0-d arrays, as before (numpy scalars otherwise)
            x, y = np.asarray(x), np.asarray(y)
        return x, y, self.heading[seg]

    @cached_property
    def _x(self) -> np.ndarray:
        return np.ascontiguousarray(self.xy[:, 0])

    @cached_property
    def _y(self) -> np.ndarray:
        return np.ascontiguousarray(self.xy[:, 1])

    def project(self, points: np.ndarray) -> np.ndarray:
        """(N,) arc length of the nearest path point to each (N, 2) point."""
        pts = shapely.points(np.asarray(points, dtype=np.float64).reshape(-1, 2))
        return np.asarray(shapely.line_locate_point(self.line, pts), dtype=np.float64)

    def heading_at(self, progress: np.ndarray) -> np.ndarray:
        return self.interpolate(progress)[2]

    def offset(self, lateral_m: float) -> "PathArray":
        """The path moved ``lateral_m`` to its left (negative: right) along the vertex normals.

        Vertex normals average the adjacent segments' headings, so sharp corners are not mitred.
        """
        if lateral_m == 0.0:
            return self
        h = self.heading.copy()
        mid = wrap_angle(self.heading[:-2] + 0.5 * wrap_angle(self.heading[1:-1] - self.heading[:-2]))
        h[1:-1] = mid
        normal = np.stack([-np.sin(h), np.cos(h)], axis=1)
        return PathArray.from_points(self.xy + lateral_m * normal)

    def sub_points(self, start: float, end: float) -> np.ndarray:
        """(K, 2) vertices of the part between arc lengths ``start`` < ``end`` (clamped), ends interpolated."""
        a, b = np.clip([start, end], 0.0, self.length)
        inner = (self.s > a) & (self.s < b)
        xa, ya, _ = self.interpolate(np.array([a, b]))
        pts = np.concatenate([[[xa[0], ya[0]]], self.xy[inner], [[xa[1], ya[1]]]])
        if b - a <= _MIN_SEGMENT_M:  # a degenerate window: a tiny segment along the heading
            h = float(self.heading_at(np.array(a)))
            pts = np.array([[xa[0], ya[0]], [xa[0] + np.cos(h) * 1e-3, ya[0] + np.sin(h) * 1e-3]])
        return pts

    def corridor(self, start: float, end: float, half_width: float) -> shapely.Geometry:
        """The part [start, end] buffered by ``half_width`` with square caps (devkit's expanded path)."""
        return shapely.buffer(shapely.LineString(self.sub_points(start, end)), half_width, cap_style="square")

    def window(self, start: float, end: float) -> "PathArray":
        """A new path of the part [start, end] (arc length restarts at 0)."""
        return PathArray.from_points(self.sub_points(start, end))


def concat_baselines(lines: list[np.ndarray]) -> PathArray:
    """One path through consecutive (N_i, 2) baselines (shared end/start vertices merged)."""
    if not lines:
        raise ValueError("no baselines to join")
    return PathArray.from_points(np.concatenate([np.asarray(l, dtype=np.float64).reshape(-1, 2) for l in lines]))
