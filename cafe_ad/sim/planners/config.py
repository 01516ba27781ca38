"""``planners:`` section of params.yaml: the knobs of the closed-loop planners.

No defaults here: every value lives in params.yaml with a comment naming the devkit / tuplan_garage
/ PLUTO value it mirrors. ``load_planner_config()`` reads and validates the section.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cafe_ad.config import DEFAULT_PARAMS, load_section
from cafe_ad.idm import IdmLaw, devkit_law


@dataclass(frozen=True)
class IdmParams:
    """One IDM law (Treiber): v' = a[1 - (v/v0)^delta - (s*/s)^2], s* = s0 + vT + v dv / (2 sqrt(ab)).

    Attributes:
        min_gap_m: s0. headway_s: T. accel_max_mps2: a (also the upper accel clip).
        decel_max_mps2: b (the lower accel clip is -b). exponent: delta.
        clip_negative_speed: v >= 0 after each step (devkit True, tuplan's batch IDM False).
    """

    min_gap_m: float
    headway_s: float
    accel_max_mps2: float
    decel_max_mps2: float
    exponent: float
    clip_negative_speed: bool

    def validate(self) -> None:
        if self.accel_max_mps2 <= 0 or self.decel_max_mps2 <= 0 or self.min_gap_m <= 0:
            raise ValueError("accel_max_mps2, decel_max_mps2 and min_gap_m must be > 0")

    def law(self) -> IdmLaw:
        """These parameters as the project's IDM law (the devkit's form)."""
        return devkit_law(
            self.min_gap_m,
            self.headway_s,
            self.accel_max_mps2,
            self.decel_max_mps2,
            self.exponent,
            self.clip_negative_speed,
        )


@dataclass(frozen=True)
class IdmPlannerConfig:
    """The devkit IDM planner (``idm_planner.yaml``).

    Attributes:
        target_velocity_mps: v0 when the first lane has no speed limit.
        idm: the law. num_samples / sample_interval_s: output poses after the current one.
        occupancy_radius_m: objects within this of the ego centre are considered.
    """

    target_velocity_mps: float
    idm: IdmParams
    num_samples: int
    sample_interval_s: float
    occupancy_radius_m: float


@dataclass(frozen=True)
class ForecastConfig:
    """PDM observation (``PDMObservation``).

    Attributes:
        radius_m: objects within this of the ego centre.
        max_vehicles, max_pedestrians, max_bicycles, max_static: nearest-first caps per group.
        map_interval_s: spacing of the forecast maps. horizon_s: last map time.
    """

    radius_m: float
    max_vehicles: int
    max_pedestrians: int
    max_bicycles: int
    max_static: int
    map_interval_s: float
    horizon_s: float


@dataclass(frozen=True)
class ComfortBounds:
    """nuPlan ego_is_comfortable bounds; all strict. Signals as in metrics/utils/state_extractors.

    Attributes: lon accel range (min, max) m/s^2, |lat accel|, |jerk|, |lon jerk| m/s^3,
        |yaw rate| rad/s, |yaw accel| rad/s^2; savgol windows/orders of the accel, jerk and yaw
        filters (each capped at the signal length).
    """

    min_lon_accel_mps2: float
    max_lon_accel_mps2: float
    max_abs_lat_accel_mps2: float
    max_abs_jerk_mps3: float
    max_abs_lon_jerk_mps3: float
    max_abs_yaw_rate_radps: float
    max_abs_yaw_accel_radps2: float
    accel_window: int
    accel_poly_order: int
    jerk_window: int
    jerk_poly_order: int
    yaw_rate_window: int
    yaw_rate_poly_order: int
    yaw_accel_window: int
    yaw_accel_poly_order: int


@dataclass(frozen=True)
class ScorerConfig:
    """The proposal scorer (tuplan ``PDMScorer``; PLUTO ``TrajectoryEvaluator`` differs by these knobs).

    Attributes:
        weight_progress, weight_ttc, weight_speed_limit, weight_comfort: weighted-mean weights.
        static_collision_score: multiplier of an at-fault hit on a static object (agents: 0).
        red_light_collision: an overlap with a red-light polygon is an at-fault collision (PLUTO).
        stopped_speed_mps: ego / track speed at or below which a collision is STOPPED_* (devkit 0.05).
        ttc_stopped_speed_mps: TTC is skipped below this ego speed.
        ttc_future_steps: constant-velocity look-ahead offsets, in sim steps.
        ahead_angle_rad / behind_angle_rad: "ahead" below, "behind" above (devkit 30 / 150 deg).
        direction_compliance_m / direction_violation_m: oncoming distance thresholds (1 / 0.5 / 0).
        direction_per_segment: sum oncoming distance per contiguous segment (tuplan) or in total (PLUTO).
        reverse_max_frames: more frames with v_x < 0 than this gives direction 0 (< 0 disables).
        progress_min_m: below it progress is "none" (tuplan / PLUTO 0.1 m).
        max_overspeed_mps: speed-limit normaliser (nuPlan 2.23 m/s).
        uncomfortable_multiplier / low_speed_score_multiplier, low_speed_score_threshold: PLUTO's
            extra multipliers (1.0 switches them off).
        comfort: the bounds.
    """

    weight_progress: float
    weight_ttc: float
    weight_speed_limit: float
    weight_comfort: float
    static_collision_score: float
    red_light_collision: bool
    stopped_speed_mps: float
    ttc_stopped_speed_mps: float
    ttc_future_steps: tuple[int, ...]
    ahead_angle_rad: float
    behind_angle_rad: float
    direction_compliance_m: float
    direction_violation_m: float
    direction_per_segment: bool
    reverse_max_frames: int
    progress_min_m: float
    max_overspeed_mps: float
    uncomfortable_multiplier: float
    low_speed_score_multiplier: float
    low_speed_score_threshold: float
    comfort: ComfortBounds

    def validate(self) -> None:
        total = self.weight_progress + self.weight_ttc + self.weight_speed_limit + self.weight_comfort
        if total <= 0:
            raise ValueError("the scorer weights must sum to > 0")


@dataclass(frozen=True)
class PdmEmergencyConfig:
    """tuplan ``PDMEmergencyBrake``.

    Attributes:
        time_to_collision_s: brake if the chosen proposal hits at-fault within this ...
        max_ego_speed_mps: ... and ego is not faster than this.
        min_accel_mps2 / max_accel_mps2: clip of the P-controller output.
        gain_moving: P gain while v > stop_speed_mps; gain_stopped / gain_d below it.
        stop_speed_mps: switch between the two controllers.
        velocity_lead: the moving branch's pose speed = velocity_lead * (v + a) (tuplan 11/10).
    """

    time_to_collision_s: float
    max_ego_speed_mps: float
    min_accel_mps2: float
    max_accel_mps2: float
    gain_moving: float
    gain_stopped: float
    gain_d: float
    stop_speed_mps: float
    velocity_lead: float


@dataclass(frozen=True)
class PdmConfig:
    """PDM-Closed (``pdm_closed_planner.yaml``).

    Attributes:
        lookahead_roadblocks: the centreline goal is this many route roadblocks ahead (Dijkstra).
        lateral_offsets_m: proposal paths relative to the centreline (left positive).
        speed_fractions: IDM targets as fractions of the lane speed limit.
        fallback_speed_limit_mps: the limit where the lane has none.
        idm: the proposals' IDM law. dt_s: proposal / simulation step.
        proposal_horizon_s: scored horizon. output_horizon_s: the returned trajectory's.
        lead_refresh_steps: the lead is recomputed every this many steps.
        first_step_lead_at_origin: tuplan's released first-step quirk (closed-loop §8.7).
        forecast, scorer, emergency: see their classes.
    """

    lookahead_roadblocks: int
    lateral_offsets_m: tuple[float, ...]
    speed_fractions: tuple[float, ...]
    fallback_speed_limit_mps: float
    idm: IdmParams
    dt_s: float
    proposal_horizon_s: float
    output_horizon_s: float
    lead_refresh_steps: int
    first_step_lead_at_origin: bool
    forecast: ForecastConfig
    scorer: ScorerConfig
    emergency: PdmEmergencyConfig

    @property
    def num_proposals(self) -> int:
        return len(self.lateral_offsets_m) * len(self.speed_fractions)

    @property
    def proposal_steps(self) -> int:
        return int(round(self.proposal_horizon_s / self.dt_s))

    @property
    def output_steps(self) -> int:
        return int(round(self.output_horizon_s / self.dt_s))


@dataclass(frozen=True)
class HybridEmergencyConfig:
    """PLUTO ``EmergencyBrake``: brake if time to collision <= max(v / |min_accel| + margin, min_time).

    Attributes:
        max_ego_speed_mps, min_accel_mps2, margin_s, min_time_s: the trigger.
        emergency_decel_mps2: soft braking is possible if ttc > v / |this| + margin.
        soft_min_accel_mps2 / hard_accel_mps2: the two braking profiles (a >= -4 / -4.5).
        speed_gain: the zero-speed reference's LQR gain (a = -gain * v; devkit 10/11).
    """

    max_ego_speed_mps: float
    min_accel_mps2: float
    margin_s: float
    min_time_s: float
    emergency_decel_mps2: float
    soft_min_accel_mps2: float
    hard_accel_mps2: float
    speed_gain: float


@dataclass(frozen=True)
class LearnedConfig:
    """The learned planner.

    Attributes:
        checkpoint: path of the trained model checkpoint (None: the caller passes a model).
        device: torch device string.
    The model's trajectory steps are its features' frames apart (``FeatureConfig.dt_s`` of the
    configuration stored in the checkpoint): no spacing is restated here.
    """

    checkpoint: str | None
    device: str


@dataclass(frozen=True)
class HybridConfig:
    """PLUTO's post-processing.

    Attributes:
        top_k: learned candidates rescored. ref_free_score: learning score of the ref-free one.
        learning_weight: final = rule score + learning_weight * learning score.
        horizon_s: evaluated horizon. scorer / emergency: see their classes.
    """

    top_k: int
    ref_free_score: float
    learning_weight: float
    horizon_s: float
    scorer: ScorerConfig
    emergency: HybridEmergencyConfig


@dataclass(frozen=True)
class PlannerConfig:
    """Every planner's knobs."""

    idm: IdmPlannerConfig
    pdm: PdmConfig
    learned: LearnedConfig
    hybrid: HybridConfig


def load_planner_config(path: Path = DEFAULT_PARAMS) -> PlannerConfig:
    """Read ``planners:`` from ``path`` (strict: unknown, missing or mistyped keys raise)."""
    return load_section(PlannerConfig, "planners", path)
