"""Road lanes: one roadblock per road edge and direction, lanes offset to the traffic side."""

from __future__ import annotations

import numpy as np

from cafe_ad.synth.town.config import TownConfig
from cafe_ad.synth.town.draft import Approach, LaneDraft, TownDraft
from cafe_ad.synth.town.geometry import straight
from cafe_ad.synth.town.grid import Layout, NodeKind

# Legs whose directions' |cross product| is below this are collinear (the same road through a node).
PARALLEL_SIN = 0.5


def lane_offsets(n_lanes: int, lane_width_m: float, left_hand: bool) -> np.ndarray:
    """(n,) lateral offsets (+ = left of the driving direction) of lane_index 0..n-1 from the
    road centre. Index 0 is the leftmost lane: next to the centre line when driving on the
    right, at the curb when driving on the left."""
    i = np.arange(n_lanes)
    if left_hand:
        return (n_lanes - i - 0.5) * lane_width_m
    return -(i + 0.5) * lane_width_m


def node_setbacks(layout: Layout, cfg: TownConfig) -> np.ndarray:
    """(E, 2) distance from each edge's end nodes to where its lanes end, metres.

    At a junction the lanes stop ``corner_setback_m`` beyond the edge of the widest crossing road
    (room for the stop line and crosswalk); at a dead end they stop ``uturn_reach_m`` short.
    """
    hw = layout.half_width(cfg)
    out = np.zeros((len(layout.edge_nodes), 2))
    d = layout.node_xy[layout.edge_nodes[:, 1]] - layout.node_xy[layout.edge_nodes[:, 0]]
    u = d / np.linalg.norm(d, axis=1, keepdims=True)
    for e, ends in enumerate(layout.edge_nodes):
        for side, node in enumerate(ends):
            kind = layout.node_kind[node]
            if kind == NodeKind.DEAD_END:
                out[e, side] = cfg.uturn_reach_m
                continue
            others = np.flatnonzero((layout.edge_nodes == node).any(axis=1))
            others = others[others != e]
            cross = np.abs(u[others, 0] * u[e, 1] - u[others, 1] * u[e, 0])
            crossing = others[cross > PARALLEL_SIN]
            margin = cfg.corner_setback_m if kind == NodeKind.JUNCTION else cfg.driveway_setback_m
            out[e, side] = (hw[crossing].max() if len(crossing) else 0.0) + margin
    return out


def build_road_lanes(draft: TownDraft, layout: Layout, cfg: TownConfig) -> np.ndarray:
    """Add every road lane and roadblock to ``draft`` and record each node's approaches.

    Returns (E, 2) the roadblock id of each edge's a->b and b->a direction.
    """
    setback = node_setbacks(layout, cfg)
    w = cfg.lane_width_m
    edge_rb = np.zeros((len(layout.edge_nodes), 2), np.int64)
    for e, (a, b) in enumerate(layout.edge_nodes):
        pa, pb = layout.node_xy[a], layout.node_xy[b]
        u = (pb - pa) / np.linalg.norm(pb - pa)
        n_lanes = int(layout.edge_lanes[e])
        dir_lanes = []
        for k, (p0, p1, d, s0, s1) in enumerate(
            [(pa, pb, u, setback[e, 0], setback[e, 1]), (pb, pa, -u, setback[e, 1], setback[e, 0])]
        ):
            rb = draft.new_id()
            edge_rb[e, k] = rb
            nl = np.array([-d[1], d[0]])
            ids = []
            for i, off in enumerate(lane_offsets(n_lanes, w, draft.left_hand_traffic)):
                c = straight(p0 + s0 * d + off * nl, p1 - s1 * d + off * nl, cfg.sample_spacing_m)
                lane = LaneDraft(
                    draft.new_id(),
                    False,
                    c,
                    c + 0.5 * w * nl,
                    c - 0.5 * w * nl,
                    float(layout.edge_speed_mps[e]),
                    rb,
                    i,
                )
                draft.add_lane(lane)
                ids.append(lane.id)
            dir_lanes.append((rb, ids))
        (rb_ab, ab), (rb_ba, ba) = dir_lanes
        hw = n_lanes * w
        mouth_a, mouth_b = pa + setback[e, 0] * u, pb - setback[e, 1] * u
        draft.approaches[int(a)].append(Approach(int(a), e, u, mouth_a, hw, ba, ab, rb_ba, rb_ab))
        draft.approaches[int(b)].append(Approach(int(b), e, -u, mouth_b, hw, ab, ba, rb_ab, rb_ba))
    return edge_rb
