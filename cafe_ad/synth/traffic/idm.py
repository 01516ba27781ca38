"""Intelligent Driver Model (Treiber, Hennecke & Helbing 2000), vectorized over agents."""

from __future__ import annotations

import numpy as np

FREE_ROAD_GAP_M = 1e6  # gap used where nothing is ahead


def idm_accel(
    v: np.ndarray,
    v_des: np.ndarray,
    gap: np.ndarray,
    v_lead: np.ndarray,
    *,
    max_accel: np.ndarray | float,
    comfort_decel: np.ndarray | float,
    min_gap: np.ndarray | float,
    headway: np.ndarray | float,
    delta: float,
    max_decel: np.ndarray | float,
) -> np.ndarray:
    """IDM acceleration (m/s²) of agents with speed ``v`` towards an obstacle ``gap`` metres ahead
    (bumper to bumper) moving at ``v_lead``; all arrays broadcast. Clipped to [-max_decel, max_accel].

    a = a_max [1 - (v / v0)^delta - (s* / s)^2],  s* = s0 + v T + v (v - v_lead) / (2 sqrt(a_max b)).
    """
    v = np.asarray(v, dtype=np.float64)
    v0 = np.maximum(np.asarray(v_des, dtype=np.float64), 0.1)
    s = np.maximum(np.asarray(gap, dtype=np.float64), 0.05)
    s_star = min_gap + np.maximum(v * headway + v * (v - v_lead) / (2.0 * np.sqrt(max_accel * comfort_decel)), 0.0)
    a = max_accel * (1.0 - (np.maximum(v, 0.0) / v0) ** delta - (s_star / s) ** 2)
    return np.clip(a, -np.asarray(max_decel), max_accel)


def integrate_speed(v: np.ndarray, a: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One semi-implicit step: new speed clamped at 0 and the distance travelled (m)."""
    v_new = np.maximum(v + a * dt, 0.0)
    return v_new, 0.5 * (v + v_new) * dt
