"""Mutable build state of a town: ids, lane drafts and graph links, frozen into a ``RoadNetwork``."""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from cafe_ad.synth.roadnet import Area, Intersection, Lane, RoadNetwork, Turn


@dataclass
class LaneDraft:
    """A lane or connector under construction (see ``roadnet.Lane`` for the fields)."""

    id: int
    is_connector: bool
    centerline: np.ndarray
    left_boundary: np.ndarray
    right_boundary: np.ndarray
    speed_limit_mps: float
    roadblock_id: int
    lane_index: int
    turn: Turn = Turn.STRAIGHT
    intersection_id: Optional[int] = None
    stop_line_id: Optional[int] = None
    signal_group: Optional[int] = None


@dataclass
class Approach:
    """One road end at a node: the roadblock arriving there and the one leaving.

    Attributes:
        node, edge: layout indices.
        direction: (2,) unit vector out of the node along the road.
        mouth: (2,) road centre point where the lanes end / start (the setback from the node).
        half_width: road half width, metres.
        in_lanes, out_lanes: lane ids, lane_index order (0 = leftmost in the driving direction).
        in_roadblock, out_roadblock: their roadblock ids.
    """

    node: int
    edge: int
    direction: np.ndarray
    mouth: np.ndarray
    half_width: float
    in_lanes: list[int]
    out_lanes: list[int]
    in_roadblock: int
    out_roadblock: int


@dataclass
class TownDraft:
    """Everything built so far; ids come from one counter so they are unique across all kinds."""

    location: str
    epsg: int
    left_hand_traffic: bool
    next_id: int = 1
    lanes: dict[int, LaneDraft] = field(default_factory=dict)
    roadblocks: dict[int, list[int]] = field(default_factory=dict)
    roadblock_successors: dict[int, list[int]] = field(default_factory=lambda: defaultdict(list))
    successors: dict[int, list[int]] = field(default_factory=lambda: defaultdict(list))
    predecessors: dict[int, list[int]] = field(default_factory=lambda: defaultdict(list))
    intersections: dict[int, Intersection] = field(default_factory=dict)
    areas: dict[str, list[Area]] = field(default_factory=lambda: defaultdict(list))
    approaches: dict[int, list[Approach]] = field(default_factory=lambda: defaultdict(list))

    def new_id(self) -> int:
        self.next_id += 1
        return self.next_id - 1

    def add_lane(self, lane: LaneDraft) -> None:
        self.lanes[lane.id] = lane
        self.roadblocks.setdefault(lane.roadblock_id, []).append(lane.id)

    def link(self, a: int, b: int) -> None:
        """Lane ``b`` follows lane ``a``."""
        self.successors[a].append(b)
        self.predecessors[b].append(a)

    def link_roadblocks(self, a: int, b: int) -> None:
        if b not in self.roadblock_successors[a]:
            self.roadblock_successors[a].append(b)

    def add_area(self, kind: str, polygon, stop_type: Optional[int] = None) -> int:
        area = Area(self.new_id(), polygon, kind, stop_type)
        self.areas[kind].append(area)
        return area.id

    def freeze(self) -> RoadNetwork:
        """The finished, immutable-by-convention ``RoadNetwork`` (neighbours from lane_index)."""
        lanes: dict[int, Lane] = {}
        for rb, ids in self.roadblocks.items():
            ordered = sorted(ids, key=lambda i: self.lanes[i].lane_index)
            for k, lid in enumerate(ordered):
                d = self.lanes[lid]
                side = not d.is_connector
                lanes[lid] = Lane(
                    id=d.id,
                    is_connector=d.is_connector,
                    centerline=d.centerline,
                    left_boundary=d.left_boundary,
                    right_boundary=d.right_boundary,
                    speed_limit_mps=float(d.speed_limit_mps),
                    roadblock_id=rb,
                    lane_index=d.lane_index,
                    left_neighbor=ordered[k - 1] if side and k > 0 else None,
                    right_neighbor=ordered[k + 1] if side and k + 1 < len(ordered) else None,
                    successors=tuple(self.successors.get(lid, ())),
                    predecessors=tuple(self.predecessors.get(lid, ())),
                    turn=d.turn,
                    intersection_id=d.intersection_id,
                    stop_line_id=d.stop_line_id,
                    signal_group=d.signal_group,
                )
        return RoadNetwork(
            location=self.location,
            epsg=self.epsg,
            left_hand_traffic=self.left_hand_traffic,
            lanes=dict(sorted(lanes.items())),
            roadblocks={k: tuple(v) for k, v in sorted(self.roadblocks.items())},
            roadblock_successors={k: tuple(self.roadblock_successors.get(k, ())) for k in sorted(self.roadblocks)},
            intersections=dict(sorted(self.intersections.items())),
            areas={k: list(v) for k, v in self.areas.items()},
        )
