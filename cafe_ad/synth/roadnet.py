"""The synthetic town as a lane graph: the contract between the town builder and the traffic.

``cafe_ad.synth.town`` builds a ``RoadNetwork`` for a location; ``cafe_ad.synth.traffic`` and the
expert driver move along its lanes; ``cafe_ad.synth.town`` also turns it into nuPlan map layers.
All coordinates are global float64 UTM metres of the location's zone; headings are radians,
counter-clockwise from +x (east). Ids are the GeoPackage fids the map layers will carry, so a
lane id here is the ``lanes_polygons`` fid (or the ``lane_connectors`` fid for a connector) and a
traffic-light status written to a log refers to the same connector id.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from functools import cached_property
from typing import Optional

import numpy as np

from cafe_ad.geometry import wrap_angle


def polyline_s(xy: np.ndarray) -> np.ndarray:
    """(N,) float64 cumulative arclength of an (N, 2) polyline, metres (first value 0)."""
    d = np.diff(np.asarray(xy, dtype=np.float64), axis=0)
    return np.concatenate([[0.0], np.cumsum(np.hypot(d[:, 0], d[:, 1]))])


def polyline_pose_at(xy: np.ndarray, s_cum: np.ndarray, s: np.ndarray | float) -> np.ndarray:
    """(..., 3) float64 (x, y, heading) at arclength(s) ``s`` along an (N, 2) polyline.

    ``s_cum`` is ``polyline_s(xy)``; ``s`` is clamped to [0, length]. The heading is the one of
    the segment holding the point (piecewise constant, like the devkit's discrete path).
    """
    s = np.clip(np.asarray(s, dtype=np.float64), 0.0, s_cum[-1])
    x = np.interp(s, s_cum, xy[:, 0])
    y = np.interp(s, s_cum, xy[:, 1])
    seg = np.clip(np.searchsorted(s_cum, s, side="right") - 1, 0, len(xy) - 2)
    d = xy[seg + 1] - xy[seg]
    return np.stack([x, y, np.arctan2(d[..., 1], d[..., 0])], axis=-1)


class Turn(enum.IntEnum):
    """Manoeuvre of a lane connector (nuPlan's LaneConnector types)."""

    STRAIGHT = 0
    LEFT = 1
    RIGHT = 2
    UTURN = 3


class Control(enum.IntEnum):
    """How an intersection is controlled."""

    NONE = 0
    TRAFFIC_LIGHT = 1
    STOP_SIGN = 2


@dataclass(frozen=True, eq=False)  # eq=False: arrays make field-wise equality ambiguous
class Lane:
    """A lane or a lane connector.

    Attributes:
        id: fid in ``lanes_polygons`` (lane) or ``lane_connectors`` (connector); unique over both.
        is_connector: True for a connector inside an intersection.
        centerline: (N, 2) float64 baseline path, in the driving direction.
        left_boundary, right_boundary: (N, 2) float64 boundaries, in the driving direction.
        speed_limit_mps: m/s.
        roadblock_id: lane-group fid (lane) or lane-group-connector fid (connector).
        lane_index: 0 = leftmost lane of its roadblock (connectors: 0).
        left_neighbor, right_neighbor: adjacent lane ids in the same roadblock, same direction.
        successors, predecessors: lane ids reachable at the end / leading to the start.
        turn: the connector's manoeuvre (lanes: STRAIGHT).
        intersection_id: the intersection a connector crosses (lanes: None).
        stop_line_id: stop polygon at the connector's entry (signal or stop sign), if any.
        signal_group: index of the intersection's signal group controlling this connector
            (None where there is no traffic light).
    """

    id: int
    is_connector: bool
    centerline: np.ndarray
    left_boundary: np.ndarray
    right_boundary: np.ndarray
    speed_limit_mps: float
    roadblock_id: int
    lane_index: int
    left_neighbor: Optional[int]
    right_neighbor: Optional[int]
    successors: tuple[int, ...]
    predecessors: tuple[int, ...]
    turn: Turn = Turn.STRAIGHT
    intersection_id: Optional[int] = None
    stop_line_id: Optional[int] = None
    signal_group: Optional[int] = None

    @cached_property
    def s(self) -> np.ndarray:
        """(N,) float64 cumulative arclength of the centerline, metres (s[0] = 0)."""
        return polyline_s(self.centerline)

    @property
    def length(self) -> float:
        """Centerline length, metres."""
        return float(self.s[-1])

    def pose_at(self, s: np.ndarray | float) -> np.ndarray:
        """(..., 3) float64 (x, y, heading) at arclength(s) ``s`` along the centerline (clamped)."""
        return polyline_pose_at(self.centerline, self.s, s)


@dataclass(frozen=True)
class SignalPlan:
    """Fixed-time light cycle of a signalised intersection.

    Group g is green during [offsets_s[g], offsets_s[g] + green_s[g]) modulo cycle_s, then yellow
    for yellow_s, and red otherwise.
    """

    cycle_s: float
    offsets_s: tuple[float, ...]
    green_s: tuple[float, ...]
    yellow_s: float


@dataclass(frozen=True)
class Intersection:
    id: int
    polygon: "object"  # shapely Polygon
    control: Control
    signal: Optional[SignalPlan] = None


@dataclass(frozen=True)
class Area:
    """A polygonal map element: crosswalk, walkway, car park, pickup/drop-off zone, stop line."""

    id: int
    polygon: "object"  # shapely Polygon
    # 'crosswalk' | 'walkway' | 'carpark' | 'pudo' | 'stop_line' | 'road_segment' | 'generic_drivable'
    kind: str
    stop_type: Optional[int] = None  # stop_polygon_type_fid for stop lines (0 ped, 1 stop sign, 2 light)


@dataclass
class RoadNetwork:
    """One synthetic town.

    Attributes:
        location: nuPlan location name, e.g. 'us-nv-las-vegas-strip'.
        epsg: UTM zone EPSG code of the location.
        left_hand_traffic: True for sg-one-north.
        lanes: id -> Lane (lanes and connectors).
        roadblocks: roadblock or roadblock-connector id -> ids of its lanes.
        roadblock_successors: roadblock id -> successor roadblock ids (route graph).
        intersections: id -> Intersection.
        areas: kind -> list of Area.

    Geometry helpers: ``lane_polyline_s``, ``pose_at``, ``project`` (points -> lane, s, lateral,
    via a KD-tree over all centerline segments, built on first use), ``roadblock_of``,
    ``area_list``. Route helpers live in ``cafe_ad.synth.routing``.
    """

    location: str
    epsg: int
    left_hand_traffic: bool
    lanes: dict[int, Lane]
    roadblocks: dict[int, tuple[int, ...]]
    roadblock_successors: dict[int, tuple[int, ...]]
    intersections: dict[int, Intersection]
    areas: dict[str, list[Area]] = field(default_factory=dict)
    _segments: Optional["LaneSegments"] = field(default=None, init=False, repr=False, compare=False)

    # -- lane geometry ------------------------------------------------------------------------
    def lane_polyline_s(self, lane_id: int) -> np.ndarray:
        """(N,) cumulative arclength (m) of the lane's or connector's centerline."""
        return self.lanes[lane_id].s

    def pose_at(self, lane_id: int, s: np.ndarray | float) -> np.ndarray:
        """(..., 3) (x, y, heading) at arclength(s) ``s`` (m) along lane ``lane_id``."""
        return self.lanes[lane_id].pose_at(s)

    def roadblock_of(self, lane_id: int) -> int:
        """The roadblock (or roadblock connector) id holding ``lane_id``."""
        return self.lanes[lane_id].roadblock_id

    def area_list(self, kind: str) -> list[Area]:
        """The areas of one kind ('crosswalk', 'walkway', ...); empty when the town has none."""
        return self.areas.get(kind, [])

    @property
    def segments(self) -> "LaneSegments":
        """All centerline segments of the town, built on first use (for projections)."""
        if self._segments is None:
            self._segments = LaneSegments.from_lanes(self.lanes)
        return self._segments

    def project(
        self,
        points: np.ndarray,
        max_distance_m: float,
        heading: np.ndarray | None = None,
        max_heading_diff_rad: float | None = None,
    ) -> "LaneProjection":
        """Project (Q, 2) points to their nearest lane or connector centerline.

        Only centerlines within ``max_distance_m`` count; with ``heading`` (Q,) given, only
        segments whose direction is within ``max_heading_diff_rad`` of it. Exact within the radius.
        """
        return self.segments.project(points, max_distance_m, heading, max_heading_diff_rad)


@dataclass(frozen=True)
class LaneProjection:
    """Points projected to lane centerlines (struct of arrays, Q points).

    Attributes:
        lane_id: (Q,) int64 lane or connector id (-1 where ``valid`` is False).
        s: (Q,) float64 arclength of the foot point along that lane, metres.
        lateral: (Q,) float64 signed offset from the centerline, metres (+ = left of the
            driving direction).
        distance: (Q,) float64 |lateral| at the foot point, or inf where invalid.
        heading: (Q,) float64 direction of the centerline at the foot point, radians.
        valid: (Q,) bool, False where no centerline qualified.
    """

    lane_id: np.ndarray
    s: np.ndarray
    lateral: np.ndarray
    distance: np.ndarray
    heading: np.ndarray
    valid: np.ndarray


@dataclass(frozen=True)
class LaneSegments:
    """Every centerline segment of a town, struct of arrays (S segments), with a KD-tree.

    Attributes:
        start, end: (S, 2) float64 segment end points.
        lane_id: (S,) int64 owning lane id.
        s0: (S,) float64 arclength of ``start`` along its lane.
        max_len: longest segment, metres (bounds the midpoint-vs-segment distance gap).
        tree: scipy cKDTree over the segment midpoints.
    """

    start: np.ndarray
    end: np.ndarray
    lane_id: np.ndarray
    s0: np.ndarray
    max_len: float
    tree: object

    @classmethod
    def from_lanes(cls, lanes: dict[int, Lane]) -> "LaneSegments":
        from scipy.spatial import cKDTree

        ids = sorted(lanes)
        start = np.concatenate([lanes[i].centerline[:-1] for i in ids])
        end = np.concatenate([lanes[i].centerline[1:] for i in ids])
        lane_id = np.concatenate([np.full(len(lanes[i].centerline) - 1, i, np.int64) for i in ids])
        s0 = np.concatenate([lanes[i].s[:-1] for i in ids])
        seg_len = np.hypot(*(end - start).T)
        return cls(start, end, lane_id, s0, float(seg_len.max()), cKDTree(0.5 * (start + end)))

    def project(self, points, max_distance_m, heading=None, max_heading_diff_rad=None):
        """See ``RoadNetwork.project``."""
        pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
        n = len(pts)
        # A segment within r of p has its midpoint within r + len/2: query that ball, then filter.
        hits = self.tree.query_ball_point(pts, max_distance_m + 0.5 * self.max_len)
        counts = np.fromiter((len(h) for h in hits), np.int64, n)
        q = np.repeat(np.arange(n), counts)
        seg = np.fromiter((j for h in hits for j in h), np.int64, int(counts.sum()))
        a, b, p = self.start[seg], self.end[seg], pts[q]
        ab = b - a
        len2 = np.maximum((ab**2).sum(1), np.finfo(float).tiny)
        t = np.clip(((p - a) * ab).sum(1) / len2, 0.0, 1.0)
        foot = a + t[:, None] * ab
        dist = np.hypot(*(p - foot).T)
        seg_heading = np.arctan2(ab[:, 1], ab[:, 0])
        ok = dist <= max_distance_m
        if heading is not None:
            hd = np.abs(wrap_angle(np.asarray(heading, dtype=np.float64)[q] - seg_heading))
            ok &= hd <= max_heading_diff_rad
        cost = np.where(ok, dist, np.inf)
        # Per query point, the candidate of least cost (lexsort keeps the choice deterministic).
        order = np.lexsort((seg, cost, q))
        first = np.ones(len(order), bool)
        first[1:] = q[order][1:] != q[order][:-1]
        best = order[first]
        out_lane = np.full(n, -1, np.int64)
        out_s, out_lat = np.zeros(n), np.zeros(n)
        out_d, out_h = np.full(n, np.inf), np.zeros(n)
        good = best[np.isfinite(cost[best])]
        qi = q[good]
        out_lane[qi] = self.lane_id[seg[good]]
        out_s[qi] = self.s0[seg[good]] + t[good] * np.sqrt(len2[good])
        cross = ab[good, 0] * (p[good, 1] - a[good, 1]) - ab[good, 1] * (p[good, 0] - a[good, 0])
        out_lat[qi] = cross / np.sqrt(len2[good])
        out_d[qi] = dist[good]
        out_h[qi] = seg_heading[good]
        return LaneProjection(out_lane, out_s, out_lat, out_d, out_h, out_lane >= 0)
