"""``metrics`` section of params.yaml: nuPlan's closed-loop metric thresholds and CLS weights.

Values live in params.yaml with a comment citing the devkit config each one comes from
(``nuplan/planning/script/config/common/simulation_metric/**`` and the
``closed_loop_*_weighted_average`` metric aggregators).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cafe_ad.config import load_value


@dataclass(frozen=True)
class CollisionConfig:
    """no_ego_at_fault_collisions. Speeds m/s; max_violations_* are allowed counts per group."""

    stopped_speed_mps: float
    ahead_angle_deg: float
    behind_angle_deg: float
    max_violations_vru: int
    max_violations_vehicle: int
    max_violations_object: int


@dataclass(frozen=True)
class TTCConfig:
    """time_to_collision_within_bound: projection step/horizon (s), threshold (s), stopped speed."""

    time_step_s: float
    time_horizon_s: float
    least_min_ttc_s: float
    stopped_speed_mps: float

    def validate(self) -> None:
        if not 0 < self.time_step_s < self.time_horizon_s:
            raise ValueError("need 0 < time_step_s < time_horizon_s")


@dataclass(frozen=True)
class DirectionConfig:
    """driving_direction_compliance: m of backward progress over time_horizon_s."""

    compliance_threshold_m: float
    violation_threshold_m: float
    time_horizon_s: float


@dataclass(frozen=True)
class ComfortConfig:
    """ego_is_comfortable: bounds (m/s², m/s³, rad/s, rad/s²) and Savitzky-Golay settings."""

    min_lon_accel: float
    max_lon_accel: float
    max_abs_lat_accel: float
    max_abs_jerk: float
    max_abs_lon_jerk: float
    max_abs_yaw_rate: float
    max_abs_yaw_accel: float
    accel_window: int
    accel_poly: int
    jerk_window: int
    jerk_poly: int
    yaw_window: int
    yaw_rate_poly: int
    yaw_accel_poly: int
    decimals: int


@dataclass(frozen=True)
class OpenLoopConfig:
    """nuPlan's open-loop score (OLS): the devkit's ``open_loop_boxes`` metrics and aggregator.

    Attributes:
        comparison_horizons_s: (H,) whole seconds the plan is compared over (devkit 3, 5, 8).
        comparison_frequency_hz: samples per second of plan and expert, and sampled frames per
            second of the run (devkit 1).
        max_average_l2_error_m, max_final_l2_error_m: ADE / FDE thresholds (m).
        max_average_heading_error_rad, max_final_heading_error_rad: AHE / FHE thresholds (rad).
        max_displacement_m: (H,) a frame misses at a horizon when its largest displacement
            within it exceeds this (m). max_miss_rate: the largest miss rate at any horizon.
        multipliers, weights: the OLS aggregation, as ``MetricsConfig``'s.
    """

    comparison_horizons_s: tuple[int, ...]
    comparison_frequency_hz: int
    max_average_l2_error_m: float
    max_final_l2_error_m: float
    max_average_heading_error_rad: float
    max_final_heading_error_rad: float
    max_displacement_m: tuple[float, ...]
    max_miss_rate: float
    multipliers: tuple[str, ...]
    weights: dict[str, float]

    @property
    def samples(self) -> int:
        """K: plan / expert samples after the current frame (the longest horizon)."""
        return max(self.comparison_horizons_s) * self.comparison_frequency_hz

    def validate(self) -> None:
        if len(self.max_displacement_m) != len(self.comparison_horizons_s):
            raise ValueError("max_displacement_m needs one threshold per comparison horizon")
        if self.comparison_frequency_hz <= 0 or min(self.comparison_horizons_s) <= 0:
            raise ValueError("comparison_frequency_hz and the horizons must be > 0")
        if not self.weights or sum(self.weights.values()) <= 0:
            raise ValueError("open_loop weights must be non-empty with a positive sum")


@dataclass(frozen=True)
class MetricsConfig:
    """Every metric knob plus the CLS aggregation (multipliers and weights); ``open_loop``: OLS."""

    collisions: CollisionConfig
    ttc: TTCConfig
    drivable_max_violation_m: float
    direction: DirectionConfig
    score_progress_threshold_m: float
    min_progress_ratio: float
    max_overspeed_mps: float
    comfort: ComfortConfig
    route_proximal_connector_m: float
    expert_l2_heading_weight: float
    open_loop: OpenLoopConfig
    multipliers: tuple[str, ...]
    weights: dict[str, float]

    def validate(self) -> None:
        both = set(self.multipliers) & set(self.weights)
        if both:
            raise ValueError(f"metrics both multiplier and weighted: {sorted(both)}")
        if not self.weights or sum(self.weights.values()) <= 0:
            raise ValueError("weights must be non-empty with a positive sum")


FAILED_EXCLUDED, FAILED_ZERO = "excluded", "zero"
FAILED_POLICIES = (FAILED_EXCLUDED, FAILED_ZERO)


@dataclass(frozen=True)
class EvaluateConfig:
    """``evaluate`` section.

    Attributes:
        failed_scenarios: how a failed simulation (its planner or simulation raised) counts in the
            aggregate: 'excluded' (left out, as the devkit, which writes no metrics for it) or
            'zero' (scored 0). Either way it is a row of the results with its error.
        workers: simulation processes.
        stationary_observations: the observation models the mine stage's stationary set is run
            with (the Test14 splits get every one).
        planner_splits: planner -> the mined splits it is run on (a planner not listed: all);
            what the report and the analyses read of it is enough.
        planner_observations: planner -> its observation models (not listed: all).
    """

    failed_scenarios: str
    workers: int
    stationary_observations: tuple[str, ...]
    planner_splits: dict[str, tuple[str, ...]]
    planner_observations: dict[str, tuple[str, ...]]

    @property
    def failed_as_zero(self) -> bool:
        return self.failed_scenarios == FAILED_ZERO

    def validate(self) -> None:
        from cafe_ad.outputs import MINED_SPLITS, OBSERVATIONS

        for name, allowed, table in (
            ("planner_splits", MINED_SPLITS, self.planner_splits),
            ("planner_observations", OBSERVATIONS, self.planner_observations),
        ):
            for planner, values in table.items():
                unknown = sorted(set(values) - set(allowed))
                if unknown or not values:
                    raise ValueError(f"{name}.{planner}: {unknown or 'empty'} (known: {list(allowed)})")
        if self.failed_scenarios not in FAILED_POLICIES:
            raise ValueError(f"failed_scenarios must be one of {FAILED_POLICIES}, got {self.failed_scenarios!r}")


def failed_as_zero(params: Path) -> bool:
    """``evaluate.failed_scenarios == 'zero'``, reading that key alone (what the analyze and report
    stages read of ``evaluate``; they declare just it in dvc.yaml)."""
    return load_value(params, "evaluate.failed_scenarios", str) == FAILED_ZERO
