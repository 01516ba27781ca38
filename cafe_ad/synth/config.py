"""Parameters of the synthetic world (``synth:`` in params.yaml); no values here, only names and types.

``SynthConfig`` composes the town builder's ``TownConfig`` (``synth.town``) and the taggers'
``TaggerConfig`` (``synth.tags``), which their own packages define. The traffic, the expert and
the episode mix are configured by the dataclasses below; every value is documented in params.yaml.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any


@dataclass(frozen=True)
class IdmConfig:
    """Intelligent Driver Model (Treiber et al.) parameters: m, s, m/s²."""

    max_accel: float
    comfort_decel: float
    min_gap_m: float
    time_headway_s: float
    delta: float
    max_decel: float

    def validate(self) -> None:
        if min(self.max_accel, self.comfort_decel, self.max_decel, self.time_headway_s) <= 0:
            raise ValueError("accelerations and the time headway must be positive")


@dataclass(frozen=True)
class VehicleConfig:
    """Ordinary and long vehicles (box sizes in m, speeds relative to the lane speed limit)."""

    car_length_m: tuple[float, float]
    car_width_m: tuple[float, float]
    car_height_m: tuple[float, float]
    long_fraction: float
    long_length_m: tuple[float, float]
    long_width_m: float
    long_height_m: float
    scripted_long_speed_factor: float  # the long_vehicle episode's bus/truck: desired speed / speed limit
    speed_factor: tuple[float, float]
    turn_weights: tuple[float, float, float, float]  # STRAIGHT, LEFT, RIGHT, UTURN
    lane_change_rate_per_s: float
    lane_change_duration_s: float
    lane_change_max_heading_rad: float  # a lane change lasts long enough never to cross steeper than this
    lane_change_min_speed_mps: float  # ... and starts only while driving at least this fast
    lane_change_gap_m: float
    parked_curb_offset_m: float


@dataclass(frozen=True)
class IntersectionConfig:
    """Right-of-way rules at intersections."""

    stop_speed_mps: float  # counts as stopped at a stop sign below this speed
    stop_window_m: float  # ... within this distance of the stop line
    stop_wait_s: float  # minimum full-stop time at a stop sign
    request_distance_m: float  # a vehicle asks for its connector within this distance of the entry
    stop_margin_m: float  # vehicles stop this far before the stop line / crosswalk / obstacle
    conflict_distance_m: float  # connectors passing closer than this conflict (one at a time)
    conflict_box_m: tuple[float, float]  # ... and so do those whose areas swept by a box this long x wide overlap
    conflict_long_box_m: tuple[float, float]  # ... the box swept by vehicles longer than conflict_box_m's length
    yield_timeout_s: float  # a request waiting this long at the line reserves its connector (no starvation)
    box_exit_speed_mps: float  # don't block the box: a vehicle slower than this on the exit lane needs room behind it


@dataclass(frozen=True)
class PedestrianTrafficConfig:
    """Pedestrians on walkways and crossing at crosswalks."""

    size_m: tuple[float, float, float]  # width, length, height
    speed_mps: tuple[float, float]
    walkway_per_100m: float
    crossing_rate_per_s: float  # per crosswalk, how often a new crossing pedestrian appears
    crossing_gap_s: float  # a pedestrian starts crossing when no vehicle arrives within this time
    curb_offset_m: float  # walkway pedestrians walk this far outside the outer lane boundary


@dataclass(frozen=True)
class CyclistConfig:
    """Cyclists riding at the right edge of the outer lane."""

    fraction: float  # share of spawned road users that are cyclists
    size_m: tuple[float, float, float]
    speed_mps: tuple[float, float]
    edge_offset_m: float  # lateral offset from the lane centerline towards the curb


@dataclass(frozen=True)
class StaticsConfig:
    """Construction zones and generic objects."""

    zone_length_m: tuple[float, float]
    cone_spacing_m: float
    cone_size_m: tuple[float, float, float]
    barrier_size_m: tuple[float, float, float]
    sign_size_m: tuple[float, float, float]
    zone_lateral_m: float  # cones stand this far from the lane centerline, towards the curb
    generic_per_100m: float
    generic_size_m: tuple[float, float, float]
    generic_curb_offset_m: float


@dataclass(frozen=True)
class TrafficConfig:
    """The background traffic around the ego."""

    idm: IdmConfig
    vehicles: VehicleConfig
    intersections: IntersectionConfig
    pedestrians: PedestrianTrafficConfig
    cyclists: CyclistConfig
    statics: StaticsConfig
    vehicles_per_100m: float  # moving vehicles per 100 m of lane (scaled by the episode)
    parked_per_100m: float  # parked cars per 100 m of outer lane (scaled by the episode)
    spawn_radius_m: float  # agents are kept within this distance of the ego
    spawn_min_distance_m: float  # new agents appear no closer than this to the ego (after t=0)
    spawn_interval_s: float
    despawn_radius_factor: float  # agents farther than this x spawn_radius_m are removed (a margin: no flicker)
    signal_clock_start_s: tuple[float, float]  # a drive's signal clock starts at a uniform time in this range
    max_vehicles: int


@dataclass(frozen=True)
class ExpertConfig:
    """The rule-based expert ego driver."""

    idm: IdmConfig
    speed_factor: tuple[float, float]  # desired speed = factor x speed limit, drawn per episode
    accel_noise_std: float  # m/s², low-pass filtered noise on the commanded acceleration
    accel_noise_tau_s: float
    reaction_s: tuple[float, float]  # delay before pulling away when the obstacle clears
    track_settle_s: float  # lateral error closes over d = max(min, track_settle_s * speed) (synth.tracking)
    track_settle_min_m: float
    max_lat_accel: float  # m/s², the ego slows for curves ahead to stay below this
    curve_horizon_m: float  # ... looking this far along its route
    max_steer_rad: float
    max_steer_rate: float  # rad/s
    max_jerk: float  # m/s³, limit on the commanded acceleration's rate
    stop_finish_speed_mps: float  # below this a stop behind a standing obstacle ends at a constant deceleration
    lane_change_duration_s: float  # shortest lane change (s); slower ones last longer (lane_change_max_heading_rad)
    lane_change_max_heading_rad: float  # ... so that the path crosses at most this angle to the lane
    lane_change_rate_per_s: float  # discretionary lane changes per second on lanes with a neighbour
    lane_change_cooldown_s: float  # ... at least this long apart
    lane_change_min_speed_mps: float  # ... and only while driving at least this fast
    lane_change_min_lane_s_m: float  # ... and this far into the lane (rear axle)
    turn_weights: tuple[float, float, float, float]  # the ego's route choice: STRAIGHT, LEFT, RIGHT, UTURN
    pudo_dwell_s: tuple[float, float]
    pudo_search_m: float  # pickup_dropoff: the ego drives to the nearest PUDO zone within this route length
    pudo_retry_s: float  # ... searching again this often while none is in reach
    pudo_min_ahead_m: float  # ... a stop at least this far ahead (room to brake)
    waiting_dwell_s: tuple[float, float]  # waiting: time standing at the curb (deliberate long wait)
    cruise_arterial_bonus: float  # cruise: route-choice weight multiplier of arterial lanes
    pudo_offset_m: float  # lateral shift towards the curb when pulling over
    route_horizon_m: float  # the route is extended to keep this much ahead
    start_lane_min_length_m: float  # a drive starts on a lane (not a connector) at least this long
    script_ahead_m: tuple[float, float]  # scripted agents / stops are placed this far ahead on the route
    script_lane_margins_m: tuple[float, float]  # ... at least this far after their lane's start / before its end
    pullover_start_m: float  # pulling over to the curb begins this far before a stop
    pullover_s: float  # ... and takes this long (so does pulling back out)
    stop_reached_m: float  # standing within this of its stop point, the ego dwells there


@dataclass(frozen=True)
class EpisodeKindConfig:
    """One kind of episode of the mix: how often, how long, and how it scales the world."""

    weight: float
    duration_s: tuple[float, float]
    traffic_factor: float  # x vehicles_per_100m
    parked_factor: float  # x parked_per_100m
    pedestrian_factor: float  # x walkway pedestrians
    traffic_speed_factor: float  # x the background vehicles' desired speed (congestion < 1)
    min_per_log: int  # every log holds at least this many episodes of the kind (rare kinds reach every log)


@dataclass(frozen=True)
class EpisodeMixConfig:
    """The episode mix; see ``cafe_ad.synth.episodes.EpisodeKind`` for what each kind sets up."""

    cruise: EpisodeKindConfig
    urban: EpisodeKindConfig
    congestion: EpisodeKindConfig
    red_light_queue: EpisodeKindConfig
    pickup_dropoff: EpisodeKindConfig
    crossing_pedestrians: EpisodeKindConfig
    long_vehicle: EpisodeKindConfig
    construction: EpisodeKindConfig
    lane_change: EpisodeKindConfig
    waiting: EpisodeKindConfig

    def kinds(self) -> dict[str, EpisodeKindConfig]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def validate(self) -> None:
        if sum(k.weight for k in self.kinds().values()) <= 0:
            raise ValueError("episode weights must not all be zero")


@dataclass(frozen=True)
class LogsConfig:
    """How logs are named, timed and placed."""

    start_date: str  # 'YYYY.MM.DD' of the first log; later logs follow on later days
    vehicles: tuple[int, ...]  # vehicle numbers, 'veh-NN'
    location_weights: dict[str, float]  # location -> share of logs
    lidar_offset_us: int  # ego_pose.timestamp = lidar_pc.timestamp - this (devkit: close, not equal)


@dataclass(frozen=True)
class WorldSimConfig:
    """Everything the world simulation needs (built from SynthConfig; tests build it directly)."""

    traffic: TrafficConfig
    expert: ExpertConfig
    episodes: EpisodeMixConfig
    scene_duration_s: float


@dataclass(frozen=True)
class SynthConfig:
    """``synth`` section of params.yaml."""

    seed: int
    logs: int
    log_duration_s: float
    scene_duration_s: float
    split: str
    workers: int
    naming: LogsConfig
    traffic: TrafficConfig
    expert: ExpertConfig
    episodes: EpisodeMixConfig
    town: Any  # cafe_ad.synth.town.config.TownConfig (built by synth_config_from_mapping)
    tags: Any  # cafe_ad.synth.taggers.config.TaggerConfig

    def sim(self) -> WorldSimConfig:
        return WorldSimConfig(self.traffic, self.expert, self.episodes, self.scene_duration_s)

    def validate(self) -> None:
        if self.scene_duration_s <= 0 or self.log_duration_s < self.scene_duration_s:
            raise ValueError("need 0 < scene_duration_s <= log_duration_s")
        if self.logs < 0 or self.workers < 1:
            raise ValueError("logs must be >= 0 and workers >= 1")


def synth_config_from_mapping(data: Any, *, source: str = "<params>") -> SynthConfig:
    """Build SynthConfig strictly, with ``town`` and ``tags`` typed by their owners' dataclasses."""
    from cafe_ad.config import ParamsError, from_mapping
    from cafe_ad.synth.taggers.config import TaggerConfig
    from cafe_ad.synth.town.config import TownConfig

    if not isinstance(data, dict):
        raise ParamsError(f"{source}: 'synth' must be a mapping")
    own = {k: v for k, v in data.items() if k not in ("town", "tags")}
    missing = [k for k in ("town", "tags") if k not in data]
    if missing:
        raise ParamsError(f"{source}: missing key(s) {', '.join('synth.' + k for k in missing)}")
    town = from_mapping(TownConfig, data["town"], source=source, prefix="synth.town.")
    tags = from_mapping(TaggerConfig, data["tags"], source=source, prefix="synth.tags.")
    return from_mapping(SynthConfig, {**own, "town": town, "tags": tags}, source=source, prefix="synth.")


def load_synth_config(path: Any = "params.yaml") -> SynthConfig:
    """Read ``synth`` from a params file (strict)."""
    from cafe_ad.config import ParamsError, read_yaml

    data = read_yaml(path)
    if "synth" not in data:
        raise ParamsError(f"{path}: missing section 'synth'")
    return synth_config_from_mapping(data["synth"], source=str(path))
