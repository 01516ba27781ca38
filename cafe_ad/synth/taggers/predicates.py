"""Scenario-type predicates: ego dynamics, leads, proximity, pedestrians, lane changes.

Each family is a pure vectorized function ``(ego, agents, cfg, idx) -> {type: TypeMask}`` over a
block of t frames; ``TypeMask.mask`` is (t,) bool (the condition holds) and ``TypeMask.agent``
(t,) int64 the track the type refers to (NO_AGENT where none). Families register their type
names with ``@family`` so the set of known types is static and checked. Thresholds come from
``TaggerConfig``; which are nuPlan's and which the project's is documented in params.yaml.
Map-element families live in ``predicates_map``.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from cafe_ad.synth.recording import NO_AGENT, Category, Pacifica
from cafe_ad.synth.taggers import geometry as geo
from cafe_ad.synth.taggers.config import TaggerConfig
from cafe_ad.synth.taggers.context import AgentContext, EgoContext, LaneChange
from cafe_ad.synth.taggers.mapindex import MapIndex


class TypeMask(NamedTuple):
    """(t,) bool condition and (t,) int64 interacting track (NO_AGENT where the type has none)."""

    mask: np.ndarray
    agent: np.ndarray


Family = Callable[[EgoContext, AgentContext, TaggerConfig, MapIndex], dict[str, TypeMask]]
FAMILIES: list[tuple[Family, tuple[str, ...]]] = []


def family(*types: str) -> Callable[[Family], Family]:
    """Register a predicate family and the scenario types it returns."""

    def deco(fn: Family) -> Family:
        FAMILIES.append((fn, types))
        return fn

    return deco


def plain(mask: np.ndarray) -> TypeMask:
    """A type without an interacting agent."""
    return TypeMask(mask, np.full(mask.shape, NO_AGENT, np.int64))


def nearest(cond: np.ndarray, dist: np.ndarray, frame_ok: np.ndarray | bool = True) -> TypeMask:
    """Frames where some track satisfies ``cond`` (t, N) (and ``frame_ok``), naming the nearest."""
    col, _ = geo.nearest(cond, dist)
    mask = (col >= 0) & frame_ok
    return TypeMask(mask, np.where(mask, col, NO_AGENT))


def count(cond: np.ndarray) -> np.ndarray:
    """(t,) number of tracks satisfying ``cond`` (t, N)."""
    return cond.sum(axis=1)


@family(
    "stationary",
    "low_magnitude_speed",
    "medium_magnitude_speed",
    "high_magnitude_speed",
    "high_magnitude_jerk",
    "high_lateral_acceleration",
)
def motion_types(ego: EgoContext, ag: AgentContext, cfg: TaggerConfig, idx: MapIndex) -> dict[str, TypeMask]:
    m, v = cfg.motion, ego.speed
    calm = np.abs(ego.ax) < m.low_accel
    lat = np.abs(ego.ay)
    return {
        "stationary": plain(v < m.stationary_speed),
        "low_magnitude_speed": plain((v > m.low_speed_min) & (v < m.low_speed_max) & calm),
        "medium_magnitude_speed": plain((v >= m.low_speed_max) & (v <= m.high_speed_min) & calm),
        "high_magnitude_speed": plain((v > m.high_speed_min) & calm),
        "high_magnitude_jerk": plain(np.abs(ego.jerk) > m.high_jerk),
        "high_lateral_acceleration": plain(
            (lat > m.lat_accel_min) & (lat < m.lat_accel_max) & (np.abs(ego.yaw_rate) > m.high_yaw_rate) & ~ego.turning
        ),
    }


@family(
    "stopping_with_lead",
    "following_lane_with_lead",
    "following_lane_with_slow_lead",
    "following_lane_without_lead",
    "behind_long_vehicle",
    "behind_bike",
    "behind_pedestrian_on_driveable",
)
def lead_types(ego: EgoContext, ag: AgentContext, cfg: TaggerConfig, idx: MapIndex) -> dict[str, TypeMask]:
    ld, m, v = cfg.lead, cfg.motion, ego.speed
    keep_lane = ego.lane_change == LaneChange.NONE
    lead = ag.lead
    stopping = (ego.ax < m.stop_decel) & (v < m.stop_speed)
    following = (v > ld.follow_ego_speed) & (ag.lead_speed > ld.follow_lead_speed) & (ag.lead_gap < ld.follow_gap)
    slow = (
        (v > m.stationary_speed)
        & (ag.lead_speed > m.stationary_speed)
        & (ag.lead_speed < ld.slow_lead_speed)
        & (ag.lead_gap < ld.slow_lead_gap)
    )
    ahead = ag.gap >= 0.0
    corridor = np.abs(ag.lat) < ld.corridor_half_width
    long_ = (
        ag.of(Category.VEHICLE)
        & (ag.length > ld.long_length)[None, :]
        & ag.in_path
        & (np.abs(ag.lat) < ld.long_lateral)
        & (ag.gap > ld.long_gap_min)
        & (ag.gap < ld.long_gap_max)
    )
    bike = ag.of(Category.BICYCLE) & (ag.in_path | corridor) & ahead & (ag.gap < ld.bike_gap)
    ped = ag.of(Category.PEDESTRIAN) & ag.on_drivable & corridor & ahead & (ag.gap < ld.pedestrian_gap)
    return {
        "stopping_with_lead": TypeMask(stopping & (ag.lead_gap < ld.stop_gap), lead),
        "following_lane_with_lead": TypeMask(following & keep_lane, lead),
        "following_lane_with_slow_lead": TypeMask(slow & keep_lane, lead),
        "following_lane_without_lead": plain(
            (v > ld.follow_ego_speed) & (ag.lead_gap >= ld.without_lead_gap) & keep_lane & ~ego.turning
        ),
        "behind_long_vehicle": nearest(long_, ag.gap),
        "behind_bike": nearest(bike, ag.gap),
        "behind_pedestrian_on_driveable": nearest(ped, ag.gap),
    }


@family(
    "near_multiple_vehicles",
    "stationary_in_traffic",
    "near_multiple_pedestrians",
    "near_multiple_bikes",
    "near_long_vehicle",
    "near_high_speed_vehicle",
    "near_trafficcone_on_driveable",
    "near_barrier_on_driveable",
    "near_construction_zone_sign",
    "crossed_by_vehicle",
    "crossed_by_bike",
)
def proximity_types(ego: EgoContext, ag: AgentContext, cfg: TaggerConfig, idx: MapIndex) -> dict[str, TypeMask]:
    p, v, d = cfg.proximity, ego.speed, ag.box_dist
    veh = ag.of(Category.VEHICLE) & (d < p.radius)
    moving = ag.speed > p.moving_speed
    crossing_angle = (ag.heading_diff > p.crossing_min_angle) & (ag.heading_diff < np.pi - p.crossing_min_angle)
    crossing = (
        (ag.gap >= 0.0)
        & (ag.gap < p.crossing_ahead)
        & (np.abs(ag.lat) < p.crossing_corridor)
        & crossing_angle
        & (ag.speed > p.crossing_speed)
    )
    static_near = d < p.static_object_radius
    return {
        "near_multiple_vehicles": plain((count(veh & moving) > p.min_vehicles) & (v > p.near_multiple_ego_speed)),
        "stationary_in_traffic": plain((count(veh) > p.min_vehicles) & (v < cfg.motion.stationary_speed)),
        "near_multiple_pedestrians": plain(
            count(ag.of(Category.PEDESTRIAN) & (d < p.pedestrian_radius)) > p.min_pedestrians
        ),
        "near_multiple_bikes": plain(count(ag.of(Category.BICYCLE) & (d < p.bike_radius)) > p.min_bikes),
        "near_long_vehicle": nearest(
            ag.of(Category.VEHICLE) & (ag.length > cfg.lead.long_length)[None, :] & (d < p.long_vehicle_radius), d
        ),
        "near_high_speed_vehicle": nearest(
            ag.of(Category.VEHICLE) & (ag.speed > p.high_speed_vehicle_speed) & (d < p.high_speed_vehicle_radius), d
        ),
        "near_trafficcone_on_driveable": nearest(ag.of(Category.TRAFFIC_CONE) & ag.on_drivable & static_near, d),
        "near_barrier_on_driveable": nearest(ag.of(Category.BARRIER) & ag.on_drivable & static_near, d),
        "near_construction_zone_sign": nearest(ag.of(Category.CZONE_SIGN) & static_near, d),
        "crossed_by_vehicle": nearest(ag.of(Category.VEHICLE) & crossing, ag.gap),
        "crossed_by_bike": nearest(ag.of(Category.BICYCLE) & crossing, ag.gap),
    }


@family(
    "waiting_for_pedestrian_to_cross",
    "near_pedestrian_on_crosswalk",
    "near_pedestrian_on_crosswalk_with_ego",
    "near_pedestrian_at_pickup_dropoff",
)
def pedestrian_types(ego: EgoContext, ag: AgentContext, cfg: TaggerConfig, idx: MapIndex) -> dict[str, TypeMask]:
    pc, d = cfg.pedestrian, ag.box_dist
    ped = ag.of(Category.PEDESTRIAN)
    # Time until the pedestrian enters the ego's path corridor: 0 inside, inf when moving away.
    outside = np.abs(ag.lat) - pc.corridor_half_width
    with np.errstate(divide="ignore", invalid="ignore"):
        tti = np.where(outside <= 0.0, 0.0, np.where(ag.closing_lat > 0.0, outside / ag.closing_lat, np.inf))
    waiting = ped & ag.on_crosswalk & ~ag.on_pudo & (d < pc.radius) & (ag.lon > 0.0) & (tti < pc.time_to_intersection)
    on_cw = ped & ag.on_crosswalk & (d < cfg.proximity.pedestrian_radius)
    return {
        "waiting_for_pedestrian_to_cross": nearest(waiting, d, ego.speed > cfg.motion.stationary_speed),
        "near_pedestrian_on_crosswalk": nearest(on_cw, d),
        "near_pedestrian_on_crosswalk_with_ego": nearest(on_cw, d, ego.on_crosswalk),
        "near_pedestrian_at_pickup_dropoff": nearest(ped & ag.on_pudo & (d < cfg.proximity.pedestrian_radius), d),
    }


@family(
    "changing_lane",
    "changing_lane_to_left",
    "changing_lane_to_right",
    "changing_lane_with_lead",
    "changing_lane_with_trail",
)
def lane_change_types(ego: EgoContext, ag: AgentContext, cfg: TaggerConfig, idx: MapIndex) -> dict[str, TypeMask]:
    window = cfg.map.lane_change_neighbor_window
    active = ego.lane_change != LaneChange.NONE
    in_target = ag.of(Category.VEHICLE) & (ag.lane == ego.lane_change_target[:, None]) & active[:, None]
    behind = -ag.lon - Pacifica.REAR_LENGTH - 0.5 * ag.length[None, :]  # m, ego rear to agent front
    return {
        "changing_lane": plain(active),
        "changing_lane_to_left": plain(ego.lane_change == LaneChange.LEFT),
        "changing_lane_to_right": plain(ego.lane_change == LaneChange.RIGHT),
        "changing_lane_with_lead": nearest(in_target & (ag.gap >= 0.0) & (ag.gap < window), ag.gap),
        "changing_lane_with_trail": nearest(in_target & (behind >= 0.0) & (behind < window), behind),
    }
