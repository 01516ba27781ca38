"""ego_is_comfortable (weight 2), nuplan-devkit ``ego_is_comfortable.py`` + ``state_extractors.py`` (§2.8).

Signals (windows are min(window, T); savgol mode 'interp'; values rounded to 8 decimals):

- lon / lat acceleration: ``center_acceleration_2d`` x / y, savgol(8, 2);
- jerk magnitude / lon jerk: savgol 1st derivative (15, 2, delta = mean dt) of the filtered
  |rear-axle acceleration| / filtered lon acceleration;
- yaw rate / yaw acceleration: savgol 1st (5, 2) / 2nd (5, 3) derivative of the unwrapped
  rear-axle heading (the devkit never passes its window 15 on, so 5 is used).

Comfortable = every frame strictly inside every bound.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_filter

from cafe_ad.sim.metrics.config import ComfortConfig
from cafe_ad.sim.metrics.inputs import EgoTrace
from cafe_ad.sim.metrics.registry import MetricValue, register


@dataclass(frozen=True)
class ComfortSignals:
    """(T,) filtered signals: lon/lat accel m/s², jerk / lon jerk m/s³, yaw rate rad/s, yaw accel rad/s²."""

    lon_accel: np.ndarray
    lat_accel: np.ndarray
    jerk: np.ndarray
    lon_jerk: np.ndarray
    yaw_rate: np.ndarray
    yaw_accel: np.ndarray


def _smooth(y: np.ndarray, window: int, poly: int, decimals: int) -> np.ndarray:
    return np.round(savgol_filter(y, window_length=min(window, len(y)), polyorder=poly), decimals)


def _derivative(y: np.ndarray, dt: float, window: int, poly: int, order: int, decimals: int) -> np.ndarray:
    w = min(window, len(y))
    if poly >= w:
        raise ValueError(f"savgol poly order {poly} needs a window > {poly}, have {w} frames")
    return np.round(savgol_filter(y, window_length=w, polyorder=poly, deriv=order, delta=dt), decimals)


def comfort_signals(ego: EgoTrace, cfg: ComfortConfig) -> ComfortSignals:
    dt = ego.mean_dt_s
    lon = _smooth(ego.center_ax, cfg.accel_window, cfg.accel_poly, cfg.decimals)
    lat = _smooth(ego.center_ay, cfg.accel_window, cfg.accel_poly, cfg.decimals)
    mag = _smooth(ego.accel_magnitude, cfg.accel_window, cfg.accel_poly, cfg.decimals)
    heading = np.unwrap(ego.heading)
    return ComfortSignals(
        lon_accel=lon,
        lat_accel=lat,
        jerk=_derivative(mag, dt, cfg.jerk_window, cfg.jerk_poly, 1, cfg.decimals),
        lon_jerk=_derivative(lon, dt, cfg.jerk_window, cfg.jerk_poly, 1, cfg.decimals),
        yaw_rate=_derivative(heading, dt, cfg.yaw_window, cfg.yaw_rate_poly, 1, cfg.decimals),
        yaw_accel=_derivative(heading, dt, cfg.yaw_window, cfg.yaw_accel_poly, 2, cfg.decimals),
    )


def lateral_jerk(ego: EgoTrace, cfg: ComfortConfig) -> np.ndarray:
    """(T,) m/s³, devkit ``extract_ego_jerk(acceleration_coordinate='y')``: the savgol 1st
    derivative (jerk window / poly) of the filtered lateral centre acceleration (``ego_lat_jerk``)."""
    lat = _smooth(ego.center_ay, cfg.accel_window, cfg.accel_poly, cfg.decimals)
    return _derivative(lat, ego.mean_dt_s, cfg.jerk_window, cfg.jerk_poly, 1, cfg.decimals)


def within_bounds(s: ComfortSignals, cfg: ComfortConfig) -> dict[str, bool]:
    """Per bound, is every frame strictly inside it."""
    return {
        "lon_accel": bool(np.all((s.lon_accel > cfg.min_lon_accel) & (s.lon_accel < cfg.max_lon_accel))),
        "lat_accel": bool(np.all(np.abs(s.lat_accel) < cfg.max_abs_lat_accel)),
        "jerk": bool(np.all(np.abs(s.jerk) < cfg.max_abs_jerk)),
        "lon_jerk": bool(np.all(np.abs(s.lon_jerk) < cfg.max_abs_lon_jerk)),
        "yaw_rate": bool(np.all(np.abs(s.yaw_rate) < cfg.max_abs_yaw_rate)),
        "yaw_accel": bool(np.all(np.abs(s.yaw_accel) < cfg.max_abs_yaw_accel)),
    }


@register("ego_is_comfortable")
def ego_is_comfortable(ctx) -> MetricValue:
    s = comfort_signals(ctx.ego, ctx.cfg.comfort)
    ok = within_bounds(s, ctx.cfg.comfort)
    details = {f"max_abs_{k}": float(np.max(np.abs(getattr(s, k)))) for k in ok}
    details.update({f"{k}_ok": float(v) for k, v in ok.items()})
    return MetricValue(float(all(ok.values())), True, details)
