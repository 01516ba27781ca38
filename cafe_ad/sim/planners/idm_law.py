"""The Intelligent Driver Model, vectorized (devkit ``IDMPolicy``; tuplan ``BatchIDMPolicy``).

    v' = a [1 - (v / v0)^delta - (s* / s)^2],   s* = s0 + v T + v (v - v_lead) / (2 sqrt(a b)),
    s = max(gap, s0)   (no max(0, .) clamp on s*, as the devkit)

Every argument broadcasts, so one call steps a whole batch of proposals.
"""

from __future__ import annotations

import math

import numpy as np

from cafe_ad.sim.planners.config import IdmParams


def idm_acceleration(v: np.ndarray, target_v: np.ndarray, gap: np.ndarray, lead_v: np.ndarray,
                     p: IdmParams) -> np.ndarray:
    """Unclipped IDM acceleration (m/s^2) for speed ``v``, desired speed ``target_v`` (> 0),
    bumper gap ``gap`` (m) and lead speed ``lead_v`` along the path."""
    v = np.asarray(v, dtype=np.float64)
    target = np.maximum(np.asarray(target_v, dtype=np.float64), np.finfo(np.float64).tiny)
    s_star = p.min_gap_m + v * p.headway_s + v * (v - lead_v) / (2.0 * math.sqrt(p.accel_max_mps2 * p.decel_max_mps2))
    s = np.maximum(np.asarray(gap, dtype=np.float64), p.min_gap_m)
    ratio = np.abs(v) / target
    return p.accel_max_mps2 * (1.0 - ratio ** p.exponent - (s_star / s) ** 2)


def idm_step(progress: np.ndarray, v: np.ndarray, target_v: np.ndarray, gap: np.ndarray, lead_v: np.ndarray,
             dt: float, p: IdmParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One forward-Euler step: accel clipped to [-b, a]; progress advances with the new speed.

    Returns:
        (progress, v, accel) after the step.
    """
    # minimum / maximum: np.clip's values without its per-call overhead (called per IDM step)
    a = np.minimum(np.maximum(idm_acceleration(v, target_v, gap, lead_v, p), -p.decel_max_mps2), p.accel_max_mps2)
    v_new = v + a * dt
    if p.clip_negative_speed:
        v_new = np.maximum(v_new, 0.0)
    return progress + v_new * dt, v_new, a
