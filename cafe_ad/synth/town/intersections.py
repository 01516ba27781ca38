"""Junctions: lane connectors (straight / left / right / u-turn), stop lines, signal plans, polygons."""

from __future__ import annotations

import numpy as np
import shapely

from cafe_ad.geometry import wrap_angle
from cafe_ad.nuplan.map_layers import StopPolygonType
from cafe_ad.synth.roadnet import Control, Intersection, SignalPlan, Turn
from cafe_ad.synth.town.config import TownConfig
from cafe_ad.synth.town.draft import Approach, LaneDraft, TownDraft
from cafe_ad.synth.town.geometry import bezier, bezier_control_distance, left_normals, oriented_rect
from cafe_ad.synth.town.grid import Layout, NodeKind
from cafe_ad.synth.town.lanes import PARALLEL_SIN

_STRAIGHT_MAX_RAD = np.pi / 4  # |heading change| below this is a straight movement
_STOP_TYPE = {
    Control.TRAFFIC_LIGHT: StopPolygonType.TRAFFIC_LIGHT,
    Control.STOP_SIGN: StopPolygonType.STOP_SIGN,
}
STOP_LINE_KIND = "stop_line"
_MOUTH_CUT_M = 30.0  # half length of the strip beyond each mouth cut off the grown junction polygon
_MOUTH_OVERLAP_M = 0.05  # ... which keeps this much of the road: no float sliver between junction and road  # roadnet.Area.kind of stop polygons


def _cross(u: np.ndarray, v: np.ndarray) -> float:
    return float(u[0] * v[1] - u[1] * v[0])


def _heading(v: np.ndarray) -> float:
    return float(np.arctan2(v[1], v[0]))


def classify_turn(a: Approach, b: Approach) -> Turn:
    """The movement from approach ``a`` (arriving) to ``b`` (leaving), by heading change."""
    if a is b:
        return Turn.UTURN
    change = float(wrap_angle(_heading(b.direction) - _heading(-a.direction)))
    if abs(change) < _STRAIGHT_MAX_RAD:
        return Turn.STRAIGHT
    return Turn.LEFT if change > 0 else Turn.RIGHT


def lane_pairs(turn: Turn, n_in: int, n_out: int, left_hand: bool, only: bool = False) -> list[tuple[int, int]]:
    """(in lane_index, out lane_index) pairs of a movement.

    Lanes are ranked from the centre line (rank 0) to the curb. Through traffic keeps its rank, and
    so does a movement that is the only way out of its approach or the only way into its exit
    (``only``, e.g. at a corner), extra lanes merging into / fanning out of the curb lane; so no
    lane is left without a successor or predecessor. Other turns across oncoming traffic (left on
    the right-hand side, right on the left) and u-turns go centre lane to centre lane; the
    remaining turns curb lane to curb lane.
    """

    def index(rank: int, n: int) -> int:
        return n - 1 - rank if left_hand else rank

    far_turn = Turn.RIGHT if left_hand else Turn.LEFT
    if turn == Turn.STRAIGHT or (only and turn != Turn.UTURN):
        ranks = [(min(r, n_in - 1), min(r, n_out - 1)) for r in range(max(n_in, n_out))]
    elif turn in (far_turn, Turn.UTURN):
        ranks = [(0, 0)]
    else:
        ranks = [(n_in - 1, n_out - 1)]
    return [(index(ri, n_in), index(ro, n_out)) for ri, ro in ranks]


def _axes(apps: list[Approach]) -> list[int]:
    """Per approach, the index of the first approach on the same straight road (its axis)."""
    out = []
    for j, a in enumerate(apps):
        out.append(next(k for k in range(j + 1) if abs(_cross(a.direction, apps[k].direction)) < PARALLEL_SIN))
    return out


def signal_plan(n_axes: int, protected: bool, cfg: TownConfig, rng: np.random.Generator) -> SignalPlan:
    """Fixed-time plan: per axis an optional protected-turn phase, then its through phase.

    Group order = phase order: [turn(axis0)], through(axis0), [turn(axis1)], through(axis1), ...
    Every phase is followed by yellow and all-red; the cycle starts at a random offset.
    """
    cycle = float(rng.uniform(*cfg.signal_cycle_s))
    n_turn = n_axes if protected else 0
    lost = (n_axes + n_turn) * (cfg.yellow_s + cfg.all_red_s) + n_turn * cfg.protected_turn_green_s
    through = (cycle - lost) / n_axes
    if through <= 0:
        raise ValueError(f"signal cycle {cycle:.1f} s leaves no through green")
    greens = ([cfg.protected_turn_green_s, through] if protected else [through]) * n_axes
    starts = np.concatenate([[0.0], np.cumsum(np.asarray(greens) + cfg.yellow_s + cfg.all_red_s)[:-1]])
    offsets = (starts + rng.uniform(0.0, cycle)) % cycle
    return SignalPlan(cycle, tuple(map(float, offsets)), tuple(map(float, greens)), cfg.yellow_s)


def _stop_lines(draft: TownDraft, apps: list[Approach], control: Control, cfg: TownConfig) -> dict[int, int]:
    """Stop polygons at the end of every arriving lane of a controlled node: lane id -> stop id."""
    stop_of: dict[int, int] = {}
    if control not in _STOP_TYPE:
        return stop_of
    depth = cfg.stop_line_depth_m
    for a in apps:
        for lid in a.in_lanes:
            c = draft.lanes[lid].centerline
            d = (c[-1] - c[-2]) / np.linalg.norm(c[-1] - c[-2])
            rect = oriented_rect(c[-1] - 0.5 * depth * d, d, depth, cfg.lane_width_m)
            stop_of[lid] = draft.add_area(STOP_LINE_KIND, rect, int(_STOP_TYPE[control]))
    return stop_of


def _movements(apps: list[Approach], kind: NodeKind, cfg: TownConfig, rng) -> list[tuple[int, int, Turn]]:
    """(from approach, to approach, turn) of a node: every pair, u-turns only where drawn or at a
    dead end (where the turnaround is the only way on)."""

    def keep(j: int, k: int) -> bool:
        if j != k or kind == NodeKind.DEAD_END:
            return True
        return len(apps) >= 4 and rng.uniform() < cfg.uturn_share

    return [(j, k, classify_turn(apps[j], apps[k])) for j in range(len(apps)) for k in range(len(apps)) if keep(j, k)]


def build_junction(draft: TownDraft, layout: Layout, cfg: TownConfig, node: int, rng: np.random.Generator) -> None:
    """Add one node's connectors, roadblock connectors, stop lines and intersection to ``draft``."""
    apps = draft.approaches[node]
    kind = NodeKind(layout.node_kind[node])
    control = Control(layout.node_control[node])
    protected = bool(layout.node_protected[node])
    far_turn = Turn.RIGHT if draft.left_hand_traffic else Turn.LEFT
    inter_id = None if kind == NodeKind.DEAD_END else draft.new_id()

    axes = _axes(apps)
    axis_rank = {ax: k for k, ax in enumerate(sorted(set(axes)))}
    per_axis = 2 if protected else 1  # group numbering of signal_plan
    stop_of = _stop_lines(draft, apps, control, cfg)
    hull_pts = [a.mouth + s * a.half_width * np.array([-a.direction[1], a.direction[0]]) for a in apps for s in (-1, 1)]
    moves = _movements(apps, kind, cfg, rng)
    n_from = np.bincount([j for j, _, t in moves if t != Turn.UTURN], minlength=len(apps))
    n_into = np.bincount([k for _, k, t in moves if t != Turn.UTURN], minlength=len(apps))
    for j, k, turn in moves:
        group = None
        if control == Control.TRAFFIC_LIGHT:
            base = axis_rank[axes[j]] * per_axis
            group = base if protected and turn in (far_turn, Turn.UTURN) else base + per_axis - 1
        only = bool(n_from[j] == 1 or n_into[k] == 1)
        for conn in _add_movement(draft, apps[j], apps[k], turn, only, inter_id, group, stop_of, cfg):
            hull_pts.extend([conn.left_boundary, conn.right_boundary])
    if inter_id is None:
        return
    hull = _with_gutter(
        shapely.MultiPoint(np.vstack([np.atleast_2d(p) for p in hull_pts])).convex_hull, apps, cfg.gutter_m
    )
    signal = signal_plan(len(axis_rank), protected, cfg, rng) if control == Control.TRAFFIC_LIGHT else None
    draft.intersections[inter_id] = Intersection(inter_id, hull, control, signal)


def _with_gutter(hull: shapely.Polygon, apps: list[Approach], gutter_m: float) -> shapely.Polygon:
    """The junction polygon grown by the drivable gutter beyond its connectors' outer boundaries
    (the road surface reaches the curb), cut back at every mouth so that it does not run into the
    road segments."""
    if gutter_m <= 0.0:
        return hull
    grown = hull.buffer(gutter_m, join_style="mitre")
    beyond = [
        oriented_rect(
            a.mouth + (_MOUTH_CUT_M + _MOUTH_OVERLAP_M) * a.direction,
            a.direction,
            2.0 * _MOUTH_CUT_M,
            2.0 * (a.half_width + 2.0 * gutter_m),
        )
        for a in apps
    ]
    return _largest(grown.difference(shapely.union_all(beyond)))


def _largest(geom: shapely.Geometry) -> shapely.Polygon:
    """The largest polygon of ``geom`` (a cut may leave slivers at the corners)."""
    parts = list(getattr(geom, "geoms", [geom]))
    return max(parts, key=lambda g: g.area)


def _add_movement(
    draft: TownDraft,
    a: Approach,
    b: Approach,
    turn: Turn,
    only: bool,
    inter_id: int | None,
    group: int | None,
    stop_of: dict[int, int],
    cfg: TownConfig,
) -> list[LaneDraft]:
    """One roadblock connector from ``a``'s arriving roadblock to ``b``'s leaving one, with its
    lane connectors; returns the connectors."""
    w = cfg.lane_width_m
    rbc = draft.new_id()
    draft.link_roadblocks(a.in_roadblock, rbc)
    draft.link_roadblocks(rbc, b.out_roadblock)
    out = []
    for i_in, i_out in lane_pairs(turn, len(a.in_lanes), len(b.out_lanes), draft.left_hand_traffic, only):
        src, dst = draft.lanes[a.in_lanes[i_in]], draft.lanes[b.out_lanes[i_out]]
        c = _connector_centerline(src.centerline, dst.centerline, turn, cfg)
        nl = left_normals(c)
        speed = min(src.speed_limit_mps, dst.speed_limit_mps)
        if turn != Turn.STRAIGHT:
            speed = min(speed, cfg.turn_speed_limit_mps)
        conn = LaneDraft(
            draft.new_id(),
            True,
            c,
            c + 0.5 * w * nl,
            c - 0.5 * w * nl,
            speed,
            rbc,
            0,
            turn,
            inter_id,
            stop_of.get(src.id),
            group,
        )
        draft.add_lane(conn)
        draft.link(src.id, conn.id)
        draft.link(conn.id, dst.id)
        out.append(conn)
    return out


def _connector_centerline(src: np.ndarray, dst: np.ndarray, turn: Turn, cfg: TownConfig) -> np.ndarray:
    """A Bezier from the end pose of ``src`` to the start pose of ``dst`` (u-turns reach forward)."""
    p0, p3 = src[-1], dst[0]
    h0 = _heading(src[-1] - src[-2])
    h3 = _heading(dst[1] - dst[0])
    arm = bezier_control_distance(p0, h0, p3, h3)
    if turn == Turn.UTURN:
        arm = max(arm, cfg.uturn_reach_m)
    return bezier(p0, h0, p3, h3, arm, cfg.sample_spacing_m)
