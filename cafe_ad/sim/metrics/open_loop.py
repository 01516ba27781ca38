"""nuPlan's open-loop metrics (OLS): the planner's trajectory against the expert's future.

Devkit ``planner_expert_average_l2_error_within_bound`` and the four metrics built on it
(``open_loop_boxes``, reference §7):

- frames f = 0, s, 2s, ... of the run with s = iteration rate / comparison frequency (every 10th
  at 10 Hz and 1 Hz); at each, the plan made there and the logged expert are compared at the K
  times t_f + k / frequency, k = 1..K (K = longest horizon x frequency), box-centre poses;
- per frame and horizon h (n = h x frequency samples): ADE = mean of the first n displacements,
  FDE = the n-th, AHE / FHE likewise of |wrapped heading difference|, and the largest
  displacement within the first n (miss rate);
- ADE, FDE, AHE, FHE: value = mean over horizons and frames, score max(0, 1 - value / threshold);
- miss rate per horizon = share of frames whose largest displacement exceeds that horizon's
  threshold; score 1 when every horizon's rate is <= max_miss_rate, else 0.

A plan shorter than a comparison time is held at its last pose (the devkit compares its last
state with the expert at the plan's end instead, for the final sample; every planner here plans
8 s). A frame whose expert future is not in the log (a window near the log's end) is left out;
with no frame left the metrics are invalid (NaN).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from cafe_ad.geometry import wrap_angle
from cafe_ad.sim.metrics.config import OpenLoopConfig
from cafe_ad.sim.metrics.inputs import OpenLoopSource
from cafe_ad.sim.metrics.registry import MetricValue, register


@dataclass(frozen=True)
class OpenLoopErrors:
    """Per sampled frame (F,) and comparison time (K,): displacement (m) and |heading error| (rad).

    Attributes:
        frames: (F,) int64 run frames compared (only those with the expert's whole future).
        displacement, heading: (F, K) float64.
    """

    frames: np.ndarray
    displacement: np.ndarray
    heading: np.ndarray


def plan_poses(
    time_s: np.ndarray, x: np.ndarray, y: np.ndarray, heading: np.ndarray, at_s: np.ndarray, rear_axle_to_center: float
) -> np.ndarray:
    """(len(at_s), 3) box-centre poses of one plan at relative times ``at_s`` (linear in time,
    heading unwrapped; held at the ends)."""
    h = wrap_angle(np.interp(at_s, time_s, np.unwrap(heading)))
    px, py = np.interp(at_s, time_s, x), np.interp(at_s, time_s, y)
    return np.stack([px + rear_axle_to_center * np.cos(h), py + rear_axle_to_center * np.sin(h), h], axis=-1)


def frame_stride(frame_dt_s: float, cfg: OpenLoopConfig) -> int:
    """Run frames between two sampled frames (10 at 10 Hz and 1 Hz): only frames 0, s, 2s, ...
    are compared, so an open-loop run needs the planner only there (``simulate``'s ``plan_every``)."""
    return max(int(round(1.0 / (cfg.comparison_frequency_hz * frame_dt_s))), 1)


def open_loop_errors(src: OpenLoopSource, frame_dt_s: float, cfg: OpenLoopConfig) -> OpenLoopErrors:
    """Displacement and heading errors of every sampled frame with the expert's whole future."""
    step = frame_stride(frame_dt_s, cfg)
    k = np.arange(1, cfg.samples + 1)
    frames = np.arange(0, len(src.plan_time_s), step, dtype=np.int64)
    frames = frames[frames + k[-1] * step < len(src.expert_xy)]
    at_s = k / cfg.comparison_frequency_hz
    disp = np.zeros((len(frames), len(k)))
    head = np.zeros((len(frames), len(k)))
    for row, f in enumerate(frames):
        plan = plan_poses(
            src.plan_time_s[f], src.plan_x[f], src.plan_y[f], src.plan_heading[f], at_s, src.rear_axle_to_center
        )
        idx = f + k * step
        disp[row] = np.hypot(*(plan[:, :2] - src.expert_xy[idx]).T)
        head[row] = np.abs(wrap_angle(plan[:, 2] - src.expert_heading[idx]))
    return OpenLoopErrors(frames, disp, head)


def horizon_table(values: np.ndarray, cfg: OpenLoopConfig, reduce: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """(H, F): ``reduce`` (over axis 1) of each frame's first n = h x frequency samples, per horizon."""
    return np.stack([reduce(values[:, : h * cfg.comparison_frequency_hz]) for h in cfg.comparison_horizons_s])


def _mean(v: np.ndarray) -> np.ndarray:
    return v.mean(axis=1)


def _final(v: np.ndarray) -> np.ndarray:
    return v[:, -1]


def _max(v: np.ndarray) -> np.ndarray:
    return v.max(axis=1)


def within_bound(table: np.ndarray, threshold: float) -> MetricValue:
    """Score max(0, 1 - mean(table) / threshold); details: the mean and each horizon's mean."""
    value = float(table.mean())
    details = {"value": value, **{f"horizon_{i}": float(row.mean()) for i, row in enumerate(table)}}
    return MetricValue(max(0.0, 1.0 - value / threshold), True, details)


def miss_rate(max_displacement: np.ndarray, cfg: OpenLoopConfig) -> MetricValue:
    """1 when at every horizon the share of frames over its displacement threshold is <= max_miss_rate."""
    rates = (max_displacement > np.asarray(cfg.max_displacement_m)[:, None]).mean(axis=1)
    details = {f"horizon_{h}": float(r) for h, r in zip(cfg.comparison_horizons_s, rates)}
    return MetricValue(float(np.all(rates <= cfg.max_miss_rate)), True, details)


_UNAVAILABLE = MetricValue(float("nan"), False, {})


def _errors(ctx) -> Optional[OpenLoopErrors]:
    src: Optional[OpenLoopSource] = ctx.trace.open_loop
    if src is None:
        return None
    err = ctx.memo("open_loop_errors", lambda: open_loop_errors(src, ctx.ego.mean_dt_s, ctx.cfg.open_loop))
    return err if len(err.frames) else None


def _metric(ctx, field: str, reduce, threshold: str) -> MetricValue:
    err = _errors(ctx)
    if err is None:
        return _UNAVAILABLE
    cfg = ctx.cfg.open_loop
    return within_bound(horizon_table(getattr(err, field), cfg, reduce), getattr(cfg, threshold))


# (metric, error table, per-horizon reduction, OpenLoopConfig threshold field)
_WITHIN_BOUND = (
    ("planner_expert_average_l2_error_within_bound", "displacement", _mean, "max_average_l2_error_m"),
    ("planner_expert_final_l2_error_within_bound", "displacement", _final, "max_final_l2_error_m"),
    ("planner_expert_average_heading_error_within_bound", "heading", _mean, "max_average_heading_error_rad"),
    ("planner_expert_final_heading_error_within_bound", "heading", _final, "max_final_heading_error_rad"),
)
for _name, _field, _reduce, _threshold in _WITHIN_BOUND:
    register(_name)(lambda ctx, f=_field, r=_reduce, t=_threshold: _metric(ctx, f, r, t))


@register("planner_miss_rate_within_bound")
def planner_miss_rate(ctx) -> MetricValue:
    err = _errors(ctx)
    if err is None:
        return _UNAVAILABLE
    cfg = ctx.cfg.open_loop
    return miss_rate(horizon_table(err.displacement, cfg, _max), cfg)
