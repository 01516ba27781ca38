"""Per-frame quantities the type predicates read, derived from a Recording and its town.

``EgoContext`` holds (T,) ego-only arrays over the whole drive (temporal ones such as jerk,
distance travelled into a connector or the lane-change segment need the full sequence).
``AgentContext`` holds (t, N) relations of every track to the ego over a block of frames, so a
long drive never materialises all (T, N) arrays at once.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import shapely

from cafe_ad.geometry import wrap_angle
from cafe_ad.synth.recording import DT_S, NO_LANE, Category, Pacifica, Recording
from cafe_ad.synth.roadnet import Control, Turn
from cafe_ad.synth.taggers import geometry as geo
from cafe_ad.synth.taggers.config import TaggerConfig
from cafe_ad.synth.taggers.mapindex import MapIndex, StopType


class LaneChange:
    """Values of ``EgoContext.lane_change``."""

    NONE = 0
    LEFT = 1
    RIGHT = 2


def lut(table: np.ndarray, lane_ids: np.ndarray) -> np.ndarray:
    """``table[lane_id]`` with NO_LANE and unknown ids mapped to the table's last (no-lane) slot."""
    ids = np.asarray(lane_ids, np.int64)
    return table[np.where((ids < 0) | (ids >= table.shape[0] - 1), -1, ids)]


@dataclass
class EgoContext:
    """Ego-only per-frame quantities; every field is (T,).

    speed, ax, ay (m/s, m/s²: lon/lat acceleration), jerk (m/s³, d ax/dt), yaw_rate (rad/s);
    lane (int64 lane id or NO_LANE); on_connector, turning (on a LEFT/RIGHT/UTURN connector that is
    not a bend of the road, ``MapIndex.bend``);
    turn (int8 Turn or -1); connector_control (int8 Control); connector_travel (m driven since
    entering the current lane/connector); lane_width (m); stop_control (int8 Control of the stop
    line ending the current lane) and stop_dist (m, front bumper to that lane end, inf if none);
    on_intersection / on_tl_intersection / on_stop_intersection, on_crosswalk, on_pudo,
    on_stopline_ped / _stop_sign / _light: the ego box overlaps that map element; on_carpark: its
    centre lies in a car park;
    crosswalk_ahead: a crosswalk lies within the probe ahead of the bumper; lane_change (int8
    LaneChange, constant over each change), lane_change_target (lane id or NO_LANE).
    """

    speed: np.ndarray
    ax: np.ndarray
    ay: np.ndarray
    jerk: np.ndarray
    yaw_rate: np.ndarray
    lane: np.ndarray
    on_connector: np.ndarray
    turning: np.ndarray
    turn: np.ndarray
    connector_control: np.ndarray
    connector_travel: np.ndarray
    lane_width: np.ndarray
    stop_control: np.ndarray
    stop_dist: np.ndarray
    on_intersection: np.ndarray
    on_tl_intersection: np.ndarray
    on_stop_intersection: np.ndarray
    on_crosswalk: np.ndarray
    on_pudo: np.ndarray
    on_carpark: np.ndarray
    on_stopline_ped: np.ndarray
    on_stopline_stop_sign: np.ndarray
    on_stopline_light: np.ndarray
    crosswalk_ahead: np.ndarray
    lane_change: np.ndarray
    lane_change_target: np.ndarray

    def slice(self, a: int, b: int) -> "EgoContext":
        """The frames [a, b)."""
        return EgoContext(**{f.name: getattr(self, f.name)[a:b] for f in fields(self)})


def _stop_distance(rec: Recording, idx: MapIndex, lane: np.ndarray) -> np.ndarray:
    """(T,) m from the front bumper to the end of the current lane (projection per visited lane)."""
    out = np.full(lane.shape, np.inf)
    for lid in np.unique(lane[lane >= 0]):  # loop over visited lanes, each vectorized
        rows = np.flatnonzero(lane == lid)
        line = idx.centerlines.get(int(lid))
        if line is None:
            continue
        station = shapely.line_locate_point(line, shapely.points(rec.ego.x[rows], rec.ego.y[rows]))
        out[rows] = line.length - station - Pacifica.FRONT_LENGTH
    return out


def _lane_change(
    boxes: np.ndarray, lane: np.ndarray, idx: MapIndex, min_overlap: float
) -> tuple[np.ndarray, np.ndarray]:
    """Lane-change state: the ego box lies partly (> min_overlap m²) in a neighbour lane."""
    n = lane.shape[0]
    side = np.zeros(n, np.int8)
    target = np.full(n, NO_LANE, np.int64)
    t_i, l_i = idx.lane_tree.query(boxes, predicate="intersects")
    other = idx.lane_ids[l_i]
    left, right = lut(idx.left_neighbor, lane[t_i]), lut(idx.right_neighbor, lane[t_i])
    keep = (other == left) | (other == right)
    t_i, l_i, other, left = t_i[keep], l_i[keep], other[keep], left[keep]
    area = shapely.area(shapely.intersection(boxes[t_i], idx.lane_polys[l_i]))
    keep = area > min_overlap
    side[t_i[keep]] = np.where(other[keep] == left[keep], LaneChange.LEFT, LaneChange.RIGHT)
    target[t_i[keep]] = other[keep]
    active = side != LaneChange.NONE
    # The tracked lane switches half-way through; the direction and target of the whole change
    # are those at its first frame.
    return geo.broadcast_run_start(side, active), geo.broadcast_run_start(target, active)


def build_ego_context(rec: Recording, idx: MapIndex, cfg: TaggerConfig) -> EgoContext:
    """Derive every ego-only quantity of the drive."""
    ego = rec.ego
    lane = ego.lane_id.astype(np.int64)
    speed = ego.speed
    boxes = geo.ego_footprints(ego.x, ego.y, ego.heading)
    probe = geo.ego_boxes(
        ego.x,
        ego.y,
        ego.heading,
        Pacifica.FRONT_LENGTH + cfg.map.crosswalk_probe,
        -Pacifica.FRONT_LENGTH,
        0.5 * Pacifica.WIDTH,
    )
    turn = lut(idx.turn, lane)
    on_conn = lut(idx.is_connector, lane)
    stop_control = np.where(on_conn, Control.NONE, lut(idx.lane_end_control, lane)).astype(np.int8)
    stop_dist = np.where(stop_control != Control.NONE, _stop_distance(rec, idx, lane), np.inf)

    on_isect = np.zeros(len(boxes), bool)
    isect_ctrl = np.full(len(boxes), -1, np.int8)
    if idx.intersection_tree is not None:
        t_i, k_i = idx.intersection_tree.query(boxes, predicate="intersects")
        on_isect[t_i] = True
        isect_ctrl[t_i] = idx.intersection_control[k_i]

    stop_hit = {s: np.zeros(len(boxes), bool) for s in StopType}
    if idx.areas["stop_line"] is not None:
        t_i, k_i = idx.areas["stop_line"].query(boxes, predicate="intersects")
        for s in StopType:
            stop_hit[s][t_i[idx.stop_types[k_i] == s]] = True

    side, target = _lane_change(boxes, lane, idx, cfg.map.lane_change_min_overlap)
    return EgoContext(
        speed=speed,
        ax=ego.ax,
        ay=ego.ay,
        jerk=np.gradient(ego.ax, DT_S) if len(lane) > 1 else np.zeros_like(speed),
        yaw_rate=ego.yaw_rate,
        lane=lane,
        on_connector=on_conn,
        turning=np.isin(turn, (Turn.LEFT, Turn.RIGHT, Turn.UTURN)) & ~lut(idx.bend, lane),
        turn=turn,
        connector_control=lut(idx.connector_control, lane),
        connector_travel=geo.distance_since_run_start(speed * DT_S, lane),
        lane_width=lut(idx.width, lane),
        stop_control=stop_control,
        stop_dist=stop_dist,
        on_intersection=on_isect,
        on_tl_intersection=isect_ctrl == Control.TRAFFIC_LIGHT,
        on_stop_intersection=isect_ctrl == Control.STOP_SIGN,
        on_crosswalk=geo.hits(boxes, idx.areas["crosswalk"]),
        on_pudo=geo.hits(boxes, idx.areas["pudo"]),
        # Box centre, not box: town car parks reach into the road at their entrances.
        on_carpark=geo.hits(shapely.points(ego.center_xy()), idx.areas["carpark"]),
        on_stopline_ped=stop_hit[StopType.PED_CROSSING],
        on_stopline_stop_sign=stop_hit[StopType.STOP_SIGN],
        on_stopline_light=stop_hit[StopType.TRAFFIC_LIGHT],
        crosswalk_ahead=geo.hits(probe, idx.areas["crosswalk"]),
        lane_change=side,
        lane_change_target=target,
    )


@dataclass
class AgentContext:
    """Relations of every track to the ego over frames [start, start + t).

    Per track (N,): category (int8 Category), length (m). Per frame and track (t, N): valid;
    lane (lane id or NO_LANE); lon, lat (m, box centre in the ego rear-axle frame); gap (m,
    lon minus the ego front and half the agent length: bumper-to-box distance ahead); box_dist
    (m, centre to the ego box); speed (m/s); closing_lat (m/s, lateral speed towards the ego's
    centre line, ego frame); heading_diff (rad, |agent - ego| wrapped); in_path (its lane is on
    the ego's lane path); on_crosswalk, on_pudo, on_drivable (map flags, tested only for
    agents within the map query radius). Per frame (t,): lead (track index of the nearest
    vehicle ahead on the lane path, NO_AGENT if none), lead_gap (m, inf), lead_speed (m/s).
    """

    start: int
    category: np.ndarray
    length: np.ndarray
    valid: np.ndarray
    lane: np.ndarray
    lon: np.ndarray
    lat: np.ndarray
    gap: np.ndarray
    box_dist: np.ndarray
    speed: np.ndarray
    closing_lat: np.ndarray
    heading_diff: np.ndarray
    in_path: np.ndarray
    on_crosswalk: np.ndarray
    on_pudo: np.ndarray
    on_drivable: np.ndarray
    lead: np.ndarray
    lead_gap: np.ndarray
    lead_speed: np.ndarray

    def of(self, *cats: Category) -> np.ndarray:
        """(t, N) valid tracks of the given categories."""
        return self.valid & np.isin(self.category, cats)[None, :]


def _area_flags(tree, x, y, near) -> np.ndarray:
    """(t, N) bool: agents selected by ``near`` whose centre lies in an area of ``tree``."""
    out = np.zeros(near.shape, bool)
    if tree is None or not near.any():
        return out
    rows, cols = np.nonzero(near)
    hit = tree.query(shapely.points(x[rows, cols], y[rows, cols]), predicate="intersects")[0]
    out[rows[hit], cols[hit]] = True
    return out


def build_agent_context(
    rec: Recording, ego: EgoContext, idx: MapIndex, cfg: TaggerConfig, a: int, b: int
) -> AgentContext:
    """Relations of all tracks to the ego for frames [a, b); ``ego`` is the full-drive context."""
    ag, e = rec.agents, rec.ego
    valid = ag.valid[a:b]
    ex, ey, eh = e.x[a:b], e.y[a:b], e.heading[a:b]
    lon, lat = geo.to_ego_frame(ag.x[a:b], ag.y[a:b], ex, ey, eh)
    c, s = np.cos(eh)[:, None], np.sin(eh)[:, None]
    v_lat = -s * ag.vx[a:b] + c * ag.vy[a:b]
    gap = lon - Pacifica.FRONT_LENGTH - 0.5 * ag.length[None, :]
    box_dist = geo.distance_to_ego_box(lon, lat)
    lane = np.where(valid, ag.lane_id[a:b], NO_LANE)
    in_path = idx.in_path(ego.lane[a:b, None], lane)

    vehicle = valid & (ag.category == Category.VEHICLE)[None, :]
    ahead = vehicle & in_path & (gap >= 0.0) & (gap < cfg.lead.lookahead)
    lead, lead_gap = geo.nearest(ahead, gap)
    speed = ag.speed[a:b]
    lead_speed = geo.pick(speed, lead, 0.0)

    near = valid & (box_dist < cfg.proximity.map_query_radius)
    ped = near & (ag.category == Category.PEDESTRIAN)[None, :]
    on_road_cats = np.isin(ag.category, (Category.PEDESTRIAN, Category.TRAFFIC_CONE, Category.BARRIER))
    x, y = ag.x[a:b], ag.y[a:b]
    return AgentContext(
        start=a,
        category=ag.category,
        length=ag.length,
        valid=valid,
        lane=lane,
        lon=lon,
        lat=lat,
        gap=gap,
        box_dist=box_dist,
        speed=speed,
        closing_lat=-np.sign(lat) * v_lat,
        heading_diff=np.abs(wrap_angle(ag.heading[a:b] - eh[:, None])),
        in_path=in_path,
        on_crosswalk=_area_flags(idx.areas["crosswalk"], x, y, ped),
        on_pudo=_area_flags(idx.areas["pudo"], x, y, ped),
        on_drivable=_area_flags(idx.drivable_tree, x, y, near & on_road_cats[None, :]),
        lead=lead,
        lead_gap=lead_gap,
        lead_speed=lead_speed,
    )
