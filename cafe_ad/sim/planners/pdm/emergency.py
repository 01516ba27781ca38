"""Emergency brakes: PDM-Closed's (tuplan ``PDMEmergencyBrake``) and PLUTO's (``EmergencyBrake``).

PDM: if the chosen proposal has an at-fault collision within ``time_to_collision_s`` and ego is
not faster than ``max_ego_speed_mps``, return straight poses along the current heading at a
P-controlled "correcting" speed toward 0 (the tracker then brakes).

PLUTO: if the time to collision <= max(v / |min_accel| + margin, min_time) and v <= max speed,
brake along the chosen candidate's path: softly (a = max(-gain v, soft_min), the zero-speed
reference through the LQR) when ttc > v / |emergency_decel| + margin, else at ``hard_accel``.
"""

from __future__ import annotations

import numpy as np

from cafe_ad.sim.planners.config import HybridEmergencyConfig, PdmEmergencyConfig
from cafe_ad.sim.planners.path import PathArray
from cafe_ad.sim.state import EgoStateArray, Trajectory


def pdm_brake_needed(collision_time_s: float, ego_speed: float, cfg: PdmEmergencyConfig) -> bool:
    return bool(collision_time_s <= cfg.time_to_collision_s and ego_speed <= cfg.max_ego_speed_mps)


def pdm_correcting_speed(v: float, a: float, cfg: PdmEmergencyConfig) -> float:
    """The speed of tuplan's braking poses (centre longitudinal speed v, acceleration a)."""
    if v > cfg.stop_speed_mps:
        u = float(np.clip(-cfg.gain_moving * v, cfg.min_accel_mps2, cfg.max_accel_mps2))
        return cfg.velocity_lead * (v + u)
    u = cfg.gain_stopped * (0.0 - v) + cfg.gain_d * (-a)
    return float(np.clip(u, cfg.min_accel_mps2, cfg.max_accel_mps2))


def pdm_brake_trajectory(ego: EgoStateArray, n_steps: int, dt_s: float, cfg: PdmEmergencyConfig) -> Trajectory:
    """Straight rear-axle poses along the current heading at the correcting speed."""
    ax, _ = ego.center_acceleration()
    speed = pdm_correcting_speed(float(ego.vx), float(ax), cfg)
    t = np.arange(n_steps + 1) * dt_s
    h = float(ego.heading)
    return Trajectory.from_arrays(
        t,
        float(ego.x) + speed * t * np.cos(h),
        float(ego.y) + speed * t * np.sin(h),
        np.full_like(t, h),
        np.full_like(t, speed),
    )


def hybrid_brake_mode(time_to_collision_s: float, ego_speed: float, cfg: HybridEmergencyConfig) -> str | None:
    """None (no brake), 'soft' or 'hard' (PLUTO's trigger)."""
    trigger = max(ego_speed / abs(cfg.min_accel_mps2) + cfg.margin_s, cfg.min_time_s)
    if not (time_to_collision_s <= trigger and ego_speed <= cfg.max_ego_speed_mps):
        return None
    soft = time_to_collision_s > ego_speed / abs(cfg.emergency_decel_mps2) + cfg.margin_s
    return "soft" if soft else "hard"


def braking_profile(
    v0: float, n_steps: int, dt_s: float, mode: str, cfg: HybridEmergencyConfig
) -> tuple[np.ndarray, np.ndarray]:
    """(speed, distance) over n_steps + 1 samples for a 'soft' or 'hard' brake from ``v0``."""
    v = np.empty(n_steps + 1)
    v[0] = max(v0, 0.0)
    for k in range(n_steps):  # 80 scalar steps
        a = max(-cfg.speed_gain * v[k], cfg.soft_min_accel_mps2) if mode == "soft" else cfg.hard_accel_mps2
        v[k + 1] = max(v[k] + a * dt_s, 0.0)
    s = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt_s)])
    return v, s


def hybrid_brake_trajectory(
    ego: EgoStateArray, path_xy: np.ndarray, n_steps: int, dt_s: float, mode: str, cfg: HybridEmergencyConfig
) -> Trajectory:
    """Brake along ``path_xy`` (K, 2) (the chosen candidate's rear-axle path from the ego)."""
    v, s = braking_profile(float(ego.vx), n_steps, dt_s, mode, cfg)
    t = np.arange(n_steps + 1) * dt_s
    h0 = float(ego.heading)
    try:
        path = PathArray.from_points(np.concatenate([[[float(ego.x), float(ego.y)]], path_xy]))
    except ValueError:  # a standing candidate: brake straight ahead
        path = PathArray.from_points(np.array([[ego.x, ego.y], [ego.x + np.cos(h0), ego.y + np.sin(h0)]], float))
    x, y, h = path.interpolate(s)
    h = np.where(s <= 0.0, h0, h)
    return Trajectory.from_arrays(t, x, y, h, v)
