"""nuPlan's ego_is_comfortable, vectorized over proposals (tuplan ``pdm_comfort_metrics``).

Signals (devkit ``metrics/utils/state_extractors``), each Savitzky-Golay filtered with the
configured window capped at the horizon: centre lon/lat acceleration, d|a|/dt, d(a_lon)/dt,
heading rate and heading acceleration (unwrapped rear-axle heading). A proposal is comfortable
when every sample lies strictly inside every bound.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.signal import savgol_filter

from cafe_ad.sim.planners.config import ComfortBounds
from cafe_ad.sim.state import EgoStateArray


@lru_cache(maxsize=64)
def savgol_matrix(n: int, window: int, order: int, deriv: int, dt: float) -> np.ndarray:
    """(n, n) S with ``savgol_filter(x, window, order, deriv, delta=dt)`` == ``x @ S.T`` for any
    (..., n) x: the filter (mode 'interp', also the edge polynomial fits) is linear in x, so column
    j of S is the filter of the unit vector e_j. Built once per shape; the (P, n) @ (n, n) product
    replaces the per-call filter (the same values up to rounding, ~1e-14:
    tests/sim/test_fast_paths.py)."""
    return savgol_filter(np.eye(n), window, order, deriv=deriv, delta=dt, axis=0)


def _savgol(x: np.ndarray, window: int, order: int, deriv: int, dt: float) -> np.ndarray:
    w = min(window, x.shape[-1])
    if w <= order:  # too short to fit the polynomial: no smoothing, finite differences
        out = x
        for _ in range(deriv):
            out = np.gradient(out, dt, axis=-1) if out.shape[-1] > 1 else np.zeros_like(out)
        return out
    return x @ savgol_matrix(x.shape[-1], w, order, deriv, float(dt)).T


def is_comfortable(states: EgoStateArray, dt_s: float, b: ComfortBounds) -> np.ndarray:
    """(P,) bool for (P, T) states sampled every ``dt_s``."""
    ax, ay = states.center_acceleration()
    lon = _savgol(ax, b.accel_window, b.accel_poly_order, 0, dt_s)
    lat = _savgol(ay, b.accel_window, b.accel_poly_order, 0, dt_s)
    jerk = _savgol(np.hypot(ax, ay), b.jerk_window, b.jerk_poly_order, 1, dt_s)
    lon_jerk = _savgol(ax, b.jerk_window, b.jerk_poly_order, 1, dt_s)
    heading = np.unwrap(states.heading, axis=-1)
    yaw_rate = _savgol(heading, b.yaw_rate_window, b.yaw_rate_poly_order, 1, dt_s)
    yaw_accel = _savgol(heading, b.yaw_accel_window, b.yaw_accel_poly_order, 2, dt_s)
    ok = (lon > b.min_lon_accel_mps2) & (lon < b.max_lon_accel_mps2)
    ok &= np.abs(lat) < b.max_abs_lat_accel_mps2
    ok &= np.abs(jerk) < b.max_abs_jerk_mps3
    ok &= np.abs(lon_jerk) < b.max_abs_lon_jerk_mps3
    ok &= np.abs(yaw_rate) < b.max_abs_yaw_rate_radps
    ok &= np.abs(yaw_accel) < b.max_abs_yaw_accel_radps2
    return ok.all(axis=-1)
