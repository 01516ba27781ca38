"""``sim`` section of params.yaml: the closed-loop simulator's parameters (values and their devkit
sources are documented there; nothing here has a default)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cafe_ad.config import DEFAULT_PARAMS, load_section
from cafe_ad.idm import IdmLaw, devkit_law
from cafe_ad.nuplan.schema import CATEGORY_TYPES


@dataclass(frozen=True)
class LQRConfig:
    """The LQR tracker (devkit ``lqr_tracker.yaml``).

    Attributes:
        q_longitudinal, r_longitudinal: (1,) weights on velocity error / acceleration.
        q_lateral: (3,) weights on lateral error, heading error, steering angle. r_lateral: (1,).
        discretization_time_s: reference resampling and LQR step, s.
        tracking_horizon: LQR look-ahead in steps.
        jerk_penalty, curvature_rate_penalty, initial_curvature_penalty: least-squares
            regularisers of the velocity / curvature fit.
        stopping_proportional_gain: P gain of the stopping controller, 1/s.
        stopping_velocity_mps: below this (reference and current) the P controller is used.
    """

    q_longitudinal: tuple[float, ...]
    r_longitudinal: tuple[float, ...]
    q_lateral: tuple[float, ...]
    r_lateral: tuple[float, ...]
    discretization_time_s: float
    tracking_horizon: int
    jerk_penalty: float
    curvature_rate_penalty: float
    initial_curvature_penalty: float
    stopping_proportional_gain: float
    stopping_velocity_mps: float

    def validate(self) -> None:
        if len(self.q_longitudinal) != 1 or len(self.r_longitudinal) != 1 or len(self.r_lateral) != 1:
            raise ValueError("q_longitudinal, r_longitudinal and r_lateral take one weight each")
        if len(self.q_lateral) != 3:
            raise ValueError("q_lateral takes 3 weights (lateral error, heading error, steering angle)")
        if min(self.q_longitudinal + self.q_lateral) < 0 or min(self.r_longitudinal + self.r_lateral) <= 0:
            raise ValueError("Q weights must be >= 0 and R weights > 0")
        if self.discretization_time_s <= 0 or self.tracking_horizon < 2:
            raise ValueError("discretization_time_s must be > 0 and tracking_horizon >= 2")
        if min(self.jerk_penalty, self.curvature_rate_penalty, self.initial_curvature_penalty) <= 0:
            raise ValueError("the least-squares penalties must be > 0")


@dataclass(frozen=True)
class BicycleConfig:
    """The kinematic bicycle motion model (devkit ``kinematic_bicycle.py`` defaults).

    Attributes: max_steering_angle_rad (|δ| bound), accel_time_constant_s and
    steering_angle_time_constant_s (first-order lags of the commands).
    """

    max_steering_angle_rad: float
    accel_time_constant_s: float
    steering_angle_time_constant_s: float


@dataclass(frozen=True)
class IDMAgentsConfig:
    """Reactive agents (devkit ``idm_agents_observation.yaml``).

    Attributes:
        target_velocity_mps: IDM v0 fallback when the lane has no speed limit.
        min_gap_m (s0), headway_time_s (T), accel_max_mps2 (a), decel_max_mps2 (b),
        acceleration_exponent (δ): the IDM policy.
        minimum_path_length_m: the route is extended while path-to-go < this + v0 * T.
        max_route_len: lanes/connectors kept in an agent's route deque.
        radius_m: agents farther than this from the ego centre are removed for good.
        open_loop_types: category names replayed from the log (never IDM agents).
    """

    target_velocity_mps: float
    min_gap_m: float
    headway_time_s: float
    accel_max_mps2: float
    decel_max_mps2: float
    acceleration_exponent: float
    minimum_path_length_m: float
    max_route_len: int
    radius_m: float
    open_loop_types: tuple[str, ...]

    def law(self) -> IdmLaw:
        """The agents' IDM law (the devkit's IDMPolicy form; speeds never negative)."""
        return devkit_law(
            self.min_gap_m,
            self.headway_time_s,
            self.accel_max_mps2,
            self.decel_max_mps2,
            self.acceleration_exponent,
            True,
        )

    def validate(self) -> None:
        unknown = sorted(set(self.open_loop_types) - set(CATEGORY_TYPES))
        if unknown:
            raise ValueError(f"open_loop_types: unknown category name(s) {unknown}")
        if min(self.accel_max_mps2, self.decel_max_mps2, self.target_velocity_mps) <= 0:
            raise ValueError("target velocity, accel_max and decel_max must be > 0")


@dataclass(frozen=True)
class LogReplayConfig:
    """The expert planner (devkit ``log_future_planner.yaml``): horizon_s of future at num_poses poses."""

    horizon_s: float
    num_poses: int


@dataclass(frozen=True)
class SimConfig:
    """``sim`` section.

    Attributes:
        history_buffer_duration_s: the planner's rolling history (devkit adds one scenario step:
            2.0 s -> 22 frames at 0.1 s).
        lqr, bicycle: the two-stage controller. idm_agents: reactive observations.
        log_replay: the expert planner.
    """

    history_buffer_duration_s: float
    lqr: LQRConfig
    bicycle: BicycleConfig
    idm_agents: IDMAgentsConfig
    log_replay: LogReplayConfig


def load_sim_config(path: Path = DEFAULT_PARAMS) -> SimConfig:
    """Read the ``sim`` section of a params file."""
    return load_section(SimConfig, "sim", path)
