"""Polyline paths and the single IDM agent of the reactive observation (devkit ``IDMAgent``,
``IDMPolicy``, ``InterpolatedPath``)."""

from __future__ import annotations

from collections import deque
from typing import Callable

import numpy as np
import shapely

from cafe_ad.idm import idm_step
from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.sim.config import IDMAgentsConfig
from cafe_ad.sim.planners.boxes import box_polygon

_MIN_SEGMENT_M = 1e-9  # consecutive duplicate points (lane end = connector start) are merged
_ALLCLOSE_RTOL, _ALLCLOSE_ATOL = 1e-5, 1e-8  # numpy.allclose defaults (the zero-length path test)


class Path2D:
    """A polyline parameterised by arc length.

    Attributes: xy (P, 2) points, s (P,) cumulative arc length from 0, heading (P,) unwrapped
    vertex headings (direction of the outgoing segment; the last repeats the previous).
    """

    def __init__(self, xy: np.ndarray):
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        if len(xy) > 1:
            keep = np.r_[True, np.hypot(*np.diff(xy, axis=0).T) > _MIN_SEGMENT_M]
            xy = xy[keep]
        self.xy = xy
        seg = np.diff(xy, axis=0)
        self.s = np.r_[0.0, np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))]
        h = np.arctan2(seg[:, 1], seg[:, 0]) if len(seg) else np.zeros(0)
        self.heading = np.unwrap(np.r_[h, h[-1:]]) if len(h) else np.zeros(len(xy))

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def clamp(self, s: float) -> float:
        return float(min(max(s, 0.0), self.length))

    def pose_at(self, s: float) -> tuple[float, float, float]:
        """(x, y, heading) at arc length ``s`` (clamped): ``np.interp`` of each column, written out
        once for the three (same arithmetic: slope (f[j+1] - f[j]) / (s[j+1] - s[j]) times
        (s - s[j]) plus f[j]; the last vertex exactly), as it runs several times per agent and step."""
        s = self.clamp(s)
        if len(self.s) == 1 or s >= self.s[-1]:
            return float(self.xy[-1, 0]), float(self.xy[-1, 1]), float(self.heading[-1])
        j = int(np.searchsorted(self.s, s, side="right")) - 1
        s0, ds = self.s[j], self.s[j + 1] - self.s[j]
        (x0, y0), (x1, y1) = self.xy[j], self.xy[j + 1]
        h0, h1 = self.heading[j], self.heading[j + 1]
        return (
            float((x1 - x0) / ds * (s - s0) + x0),
            float((y1 - y0) / ds * (s - s0) + y0),
            float((h1 - h0) / ds * (s - s0) + h0),
        )

    def project(self, x: float, y: float) -> float:
        """Arc length of the point of the path nearest to (x, y)."""
        a, d = self.xy[:-1], np.diff(self.xy, axis=0)
        if not len(d):
            return 0.0
        t = np.clip(
            ((x - a[:, 0]) * d[:, 0] + (y - a[:, 1]) * d[:, 1]) / np.maximum((d**2).sum(1), _MIN_SEGMENT_M), 0, 1
        )
        dist = np.hypot(a[:, 0] + t * d[:, 0] - x, a[:, 1] + t * d[:, 1] - y)
        k = int(np.argmin(dist))
        return float(self.s[k] + t[k] * (self.s[k + 1] - self.s[k]))

    def trim(self, s0: float, s1: float) -> np.ndarray:
        """(Q, 2) points of the sub-path between arc lengths s0 <= s1 (clamped), ends interpolated."""
        s0, s1 = self.clamp(s0), self.clamp(s1)
        inner = (self.s > s0) & (self.s < s1)
        ends = [self.pose_at(s0)[:2], self.pose_at(s1)[:2]]
        return np.vstack([ends[0], self.xy[inner], ends[1]])


def start_curvature(xy: np.ndarray) -> float:
    """|curvature| at the start of a baseline (heading change of its first two segments over their
    mean length; 0 for a straight or two-point line)."""
    p = Path2D(xy)
    if len(p.xy) < 3:
        return 0.0
    return float(abs(p.heading[1] - p.heading[0]) / max(0.5 * p.s[2], _MIN_SEGMENT_M))


def _close(a: np.ndarray, b: np.ndarray) -> bool:
    """``np.allclose(a, b)`` (default tolerances) for two finite 2-D points, without its overhead."""
    return all(abs(float(u) - float(v)) <= _ALLCLOSE_ATOL + _ALLCLOSE_RTOL * abs(float(v)) for u, v in zip(a, b))


def _line(points: np.ndarray) -> shapely.LineString:
    if len(points) < 2 or _close(points[0], points[-1]):  # a zero-length path-to-go
        points = np.vstack([points[:1], points[:1] + _MIN_SEGMENT_M * 1e3])
    return shapely.LineString(points)


class IDMAgent:
    """One reactive vehicle riding the baselines of its route (box centre on the baseline)."""

    def __init__(
        self,
        token: str,
        route: list[str],
        path: Path2D,
        progress: float,
        velocity: float,
        target_velocity: float,
        length: float,
        width: float,
        height: float,
        cfg: IDMAgentsConfig,
    ):
        self.token, self.cfg = token, cfg
        self.route: deque[str] = deque(route, maxlen=cfg.max_route_len)
        self.path, self.progress, self.velocity = path, float(progress), float(velocity)
        self.target_velocity = float(target_velocity)
        self.length, self.width, self.height = length, width, height
        self._pose_key: tuple | None = None  # (path, progress) of the cached pose
        self._pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._law = cfg.law()

    # -- geometry ------------------------------------------------------------------------------
    def pose(self) -> tuple[float, float, float]:
        """Box centre pose at the progress clamped to the path (memoised until the path or the
        progress changes: it is read several times per step)."""
        key = self._pose_key
        if key is None or key[0] is not self.path or key[1] != self.progress:
            self._pose = self.path.pose_at(self.progress)
            self._pose_key = (self.path, self.progress)
        return self._pose

    def polygon(self) -> shapely.Polygon:
        x, y, h = self.pose()
        return box_polygon(x, y, h, 0.5 * self.length, 0.5 * self.width)

    def projected_footprint(self) -> shapely.Geometry:
        """Box plus the path from progress - L/2 to progress + L/2 + v T buffered by W/2."""
        ahead = self.progress + 0.5 * self.length + self.velocity * self.cfg.headway_time_s
        corridor = _line(self.path.trim(self.progress - 0.5 * self.length, ahead)).buffer(
            0.5 * self.width, cap_style="flat"
        )
        return shapely.union(corridor, self.polygon())

    def path_to_go_line(self) -> shapely.LineString:
        return _line(self.path.trim(self.progress, self.path.length))

    def progress_to_go(self) -> float:
        return self.path.length - self.progress

    # -- behaviour -----------------------------------------------------------------------------
    def plan_route(self, map_api: MapAPI, allowed: Callable[[str], bool]) -> None:
        """Extend the route while path-to-go < minimum length + v0 T: among the allowed successors
        of the last edge, the one with the least |curvature| at its start (prefer straight)."""
        cfg = self.cfg
        while self.progress_to_go() < cfg.minimum_path_length_m + self.target_velocity * cfg.headway_time_s:
            options = [e for e in map_api.successors(self.route[-1]) if allowed(e)]
            if not options:
                break
            curv = [start_curvature(map_api.baseline_path(e)) for e in options]
            edge = options[int(np.argmin(curv))]
            self.route.append(edge)
            to_go = self.path.trim(self.progress, self.path.length)
            self.path = Path2D(np.vstack([to_go, map_api.baseline_path(edge)]))
            self.progress = 0.0
        limit = map_api.speed_limit(self.route[-1])
        if limit is not None and limit > 0.0:  # devkit: v0 = the route's last edge's limit
            self.target_velocity = limit

    def step(self, gap: float, lead_velocity: float, length_rear: float, dt_s: float) -> None:
        """One forward-Euler IDM step (devkit IDMPolicy.solve_forward_euler_idm_policy) on the
        gap ``gap - length_rear`` (the devkit's IDMAgent takes the rear half-length off a path end)."""
        progress, velocity, _ = idm_step(
            self.progress, self.velocity, self.target_velocity, gap - length_rear, lead_velocity, dt_s, self._law
        )
        self.progress, self.velocity = float(progress), float(velocity)
