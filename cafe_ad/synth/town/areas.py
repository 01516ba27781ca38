"""Polygonal areas of a town: road surfaces, sidewalks, crosswalks, PUDO zones and car parks."""

from __future__ import annotations

import numpy as np

from cafe_ad.nuplan.map_layers import StopPolygonType
from cafe_ad.synth.roadnet import Control
from cafe_ad.synth.town.config import TownConfig
from cafe_ad.synth.town.draft import Approach, TownDraft
from cafe_ad.synth.town.geometry import oriented_rect
from cafe_ad.synth.town.grid import Layout, NodeKind, RoadClass

# Area kinds (``roadnet.Area.kind``), one per map layer.
ROAD_SEGMENT = "road_segment"
GENERIC_DRIVABLE = "generic_drivable"
WALKWAY = "walkway"
CROSSWALK = "crosswalk"
PUDO = "pudo"
CARPARK = "carpark"
STOP_LINE = "stop_line"  # also written by intersections.py (STOP_LINE_KIND)


def build_areas(draft: TownDraft, layout: Layout, cfg: TownConfig, rng: np.random.Generator) -> None:
    """Add every area of the town to ``draft`` (after lanes and junctions)."""
    by_edge: dict[int, list[Approach]] = {}
    for node in sorted(draft.approaches):
        for a in draft.approaches[node]:
            by_edge.setdefault(a.edge, []).append(a)
    for e in range(len(layout.edge_nodes)):
        _edge_areas(draft, layout, cfg, rng, e, by_edge[e])
    for node in range(len(layout.node_xy)):
        control = Control(layout.node_control[node])
        if layout.node_kind[node] != NodeKind.JUNCTION or control == Control.NONE:
            continue
        for a in draft.approaches[node]:
            if rng.uniform() < cfg.crosswalk_share:
                back = cfg.crosswalk_gap_m + 0.5 * cfg.crosswalk_width_m  # inside the mouth
                _crosswalk(draft, cfg, a.mouth - back * a.direction, a.direction, a.half_width)
    for edge, dead in layout.carparks:
        a = next(x for x in draft.approaches[int(dead)] if x.edge == edge)
        # a.direction points from the dead end back to the road: the car park extends away from it
        draft.add_area(
            CARPARK, oriented_rect(layout.node_xy[dead], a.direction, cfg.carpark_size_m[1], cfg.carpark_size_m[0])
        )


def _crosswalk(draft: TownDraft, cfg: TownConfig, center, direction, half_width: float) -> int:
    """A crosswalk across a road, curb to curb plus the curb gap on each side."""
    span = 2.0 * (half_width + cfg.curb_gap_m)
    return draft.add_area(CROSSWALK, oriented_rect(center, direction, cfg.crosswalk_width_m, span))


def _edge_areas(draft: TownDraft, layout: Layout, cfg: TownConfig, rng, e: int, ends: list[Approach]) -> None:
    """Surface and sidewalks of one road edge; on plain grid sections a mid-block crosswalk or,
    on arterials, pickup/drop-off zones over the curb lane."""
    a, b = ends
    u = (b.mouth - a.mouth) / np.linalg.norm(b.mouth - a.mouth)
    length = float(np.linalg.norm(b.mouth - a.mouth))
    mid = 0.5 * (a.mouth + b.mouth)
    hw = a.half_width
    surface = oriented_rect(mid, u, length, 2.0 * (hw + cfg.gutter_m))  # curb to curb, the gutters included
    if layout.edge_class[e] == RoadClass.DRIVEWAY:
        draft.add_area(GENERIC_DRIVABLE, surface)
        return
    draft.add_area(ROAD_SEGMENT, surface)
    lateral = hw + cfg.curb_gap_m + 0.5 * cfg.walkway_width_m
    normal = np.array([-u[1], u[0]])
    for side in (1.0, -1.0):
        draft.add_area(WALKWAY, oriented_rect(mid + side * lateral * normal, u, length, cfg.walkway_width_m))
    if not layout.edge_plain[e]:
        return
    if rng.uniform() < cfg.midblock_crosswalk_share:
        _crosswalk(draft, cfg, mid, u, hw)
        _ped_stop_lines(draft, cfg, mid, a.out_lanes + b.out_lanes)
        return
    if layout.edge_class[e] != RoadClass.ARTERIAL:
        return
    for end in (a, b):
        if rng.uniform() >= cfg.pudo_share:
            continue
        curb = end.out_lanes[0] if draft.left_hand_traffic else end.out_lanes[-1]
        c = draft.lanes[curb].centerline
        d = (c[-1] - c[0]) / np.linalg.norm(c[-1] - c[0])
        draft.add_area(PUDO, oriented_rect(0.5 * (c[0] + c[-1]), d, cfg.pudo_length_m, cfg.lane_width_m))


def _ped_stop_lines(draft: TownDraft, cfg: TownConfig, mid: np.ndarray, lanes: list[int]) -> None:
    """Pedestrian-crossing stop polygons on each lane, ``crosswalk_gap_m`` before a mid-block crosswalk."""
    for lid in lanes:
        c = draft.lanes[lid].centerline
        d = (c[-1] - c[0]) / np.linalg.norm(c[-1] - c[0])
        foot = c[0] + np.dot(mid - c[0], d) * d
        back = 0.5 * cfg.crosswalk_width_m + cfg.crosswalk_gap_m + 0.5 * cfg.stop_line_depth_m
        rect = oriented_rect(foot - back * d, d, cfg.stop_line_depth_m, cfg.lane_width_m)
        draft.add_area(STOP_LINE, rect, int(StopPolygonType.PED_CROSSING))
