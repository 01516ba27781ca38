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
    kind: str  # 'crosswalk' | 'walkway' | 'carpark' | 'pudo' | 'stop_line' | 'road_segment' | 'generic_drivable'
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
    """

    location: str
    epsg: int
    left_hand_traffic: bool
    lanes: dict[int, Lane]
    roadblocks: dict[int, tuple[int, ...]]
    roadblock_successors: dict[int, tuple[int, ...]]
    intersections: dict[int, Intersection]
    areas: dict[str, list[Area]] = field(default_factory=dict)
