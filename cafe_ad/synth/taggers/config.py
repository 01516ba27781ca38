"""Tagger parameters (``params.yaml`` ``synth.tags``): thresholds of every scenario type and emission.

No values here: each lives in params.yaml with a comment that says whether it is a nuPlan fact
(devkit ``docs/competition.md``) or the project's own choice (INF). Speeds m/s, accelerations
m/s², jerk m/s³, yaw rates rad/s, distances m, times s.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class MotionConfig:
    """Ego-only speed and dynamics bands."""

    stationary_speed: float  # v below this: stationary / stopped
    low_speed_min: float  # low_magnitude_speed: low_speed_min < v < low_speed_max
    low_speed_max: float
    high_speed_min: float  # high_magnitude_speed: v > high_speed_min
    low_accel: float  # "low acceleration": |a_lon| < low_accel
    high_jerk: float  # high_magnitude_jerk: |d a_lon / dt| > high_jerk
    lat_accel_min: float  # high_lateral_acceleration: lat_accel_min < |a_lat| < lat_accel_max
    lat_accel_max: float
    high_yaw_rate: float  # ... and |yaw rate| > high_yaw_rate
    stop_decel: float  # stopping_*: a_lon < stop_decel (negative) ...
    stop_speed: float  # ... and v < stop_speed
    pull_away_accel: float  # accelerating_at_*: a_lon > pull_away_accel ...
    pull_away_max_speed: float  # ... and stationary_speed < v < pull_away_max_speed

    def validate(self) -> None:
        if not (self.stationary_speed <= self.low_speed_min < self.low_speed_max <= self.high_speed_min):
            raise ValueError("need stationary_speed <= low_speed_min < low_speed_max <= high_speed_min")
        if not self.lat_accel_min < self.lat_accel_max:
            raise ValueError("need lat_accel_min < lat_accel_max")
        if self.stop_decel >= 0:
            raise ValueError("stop_decel must be negative")


@dataclass(frozen=True)
class LeadConfig:
    """Vehicles (and bikes, pedestrians) ahead in the ego's lane path; gaps are bumper to box."""

    lane_path_depth: int  # successor hops of the ego lane that still count as "its lane"
    lookahead: float  # farthest gap at which a lead is looked for
    corridor_half_width: float  # |lateral| bound for leads without a lane (bikes, pedestrians)
    stop_gap: float  # stopping_with_lead: lead gap < stop_gap
    follow_ego_speed: float  # following_lane_with_lead: ego v > follow_ego_speed ...
    follow_lead_speed: float  # ... lead v > follow_lead_speed ...
    follow_gap: float  # ... gap < follow_gap
    slow_lead_gap: float  # following_lane_with_slow_lead: gap < slow_lead_gap ...
    slow_lead_speed: float  # ... and stationary < lead v < slow_lead_speed
    without_lead_gap: float  # *_without_lead: no lead closer than this
    queue_gap: float  # *_at_traffic_light/stop_sign_with_lead: lead gap < queue_gap
    long_gap_min: float  # behind_long_vehicle: long_gap_min < gap < long_gap_max ...
    long_gap_max: float
    long_length: float  # ... length > long_length ...
    long_lateral: float  # ... |lateral| < long_lateral
    bike_gap: float  # behind_bike: bicycle gap < bike_gap
    pedestrian_gap: float  # behind_pedestrian_on_driveable: pedestrian gap < pedestrian_gap


@dataclass(frozen=True)
class ProximityConfig:
    """Counts and distances of objects around the ego (distance: object centre to ego box)."""

    radius: float  # near_multiple_vehicles / stationary_in_traffic radius
    min_vehicles: int  # strictly more than this many vehicles
    moving_speed: float  # an agent "moves" above this speed
    near_multiple_ego_speed: float  # near_multiple_vehicles: ego v > this
    pedestrian_radius: float  # near_multiple_pedestrians / near_pedestrian_* radius
    min_pedestrians: int  # near_multiple_pedestrians: strictly more than this many
    bike_radius: float  # near_multiple_bikes radius
    min_bikes: int  # near_multiple_bikes: strictly more than this many
    long_vehicle_radius: float  # near_long_vehicle radius
    high_speed_vehicle_radius: float  # near_high_speed_vehicle radius
    high_speed_vehicle_speed: float  # near_high_speed_vehicle: agent v > this
    static_object_radius: float  # near_trafficcone/barrier/construction_zone_sign radius
    map_query_radius: float  # agents farther than this are never tested against map areas
    crossing_ahead: float  # crossed_by_*: agent gap ahead < crossing_ahead ...
    crossing_corridor: float  # ... |lateral| < crossing_corridor ...
    crossing_min_angle: float  # ... heading differs from ego's by more than this (rad) ...
    crossing_speed: float  # ... and agent v > crossing_speed


@dataclass(frozen=True)
class MapConfig:
    """Map-element types: intersections, stop lines, crosswalks, lanes."""

    turn_start_window: float  # starting_*: within this distance travelled into a connector
    high_speed_turn: float  # starting_high/low_speed_turn split on ego v at the start
    stop_line_near: float  # *_at_traffic_light/stop_sign(_without_lead): front bumper to stop line
    stop_line_queue: float  # *_with_lead: front bumper to stop line when queued behind a lead
    crosswalk_probe: float  # *_at_crosswalk: crosswalk within this distance ahead of the bumper
    narrow_lane_width: float  # traversing_narrow_lane: lane width < this
    lane_change_min_overlap: float  # m²: ego box area in the adjacent lane to count as "in two lanes"
    lane_change_neighbor_window: float  # changing_lane_with_lead/trail: |lon| window in target lane


@dataclass(frozen=True)
class PedestrianConfig:
    """waiting_for_pedestrian_to_cross."""

    radius: float  # pedestrian within this distance of the ego box
    time_to_intersection: float  # pedestrian reaches the ego's corridor within this time (s)
    corridor_half_width: float  # half-width of the ego's path corridor


@dataclass(frozen=True)
class EmitConfig:
    """Labelling frequency: how (T,) type masks become sparse tag rows."""

    default_interval_s: float  # at most one tag per type per this many seconds of condition
    interval_s: dict[str, float]  # per-type overrides of default_interval_s
    rising_edge_types: tuple[str, ...]  # types tagged only at the first frame of each run
    chunk_frames: int  # frames per block when building (T, N) agent arrays (memory bound)

    def validate(self) -> None:
        if self.default_interval_s <= 0 or any(v <= 0 for v in self.interval_s.values()):
            raise ValueError("emission intervals must be positive")
        if self.chunk_frames < 1:
            raise ValueError("chunk_frames must be >= 1")


@dataclass(frozen=True)
class TaggerConfig:
    """All of ``synth.tags``."""

    motion: MotionConfig
    lead: LeadConfig
    proximity: ProximityConfig
    map: MapConfig
    pedestrian: PedestrianConfig
    emit: EmitConfig
