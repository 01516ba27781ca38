"""driving_direction_compliance (multiplier), nuplan-devkit ``driving_direction_compliance.py`` (§2.4).

Per-frame progress of the ego centre along the baseline of its (first) route object: the change
of the projected arc length since the last frame on the same object. A frame whose object
differs from the previous one resets (progress 0, and 0 again on the next frame, as the devkit's
``distance_to_start`` is None then); a frame without an object gives 0 and keeps the state.
Sums over windows of the current and previous n = horizon / mean dt frames; m = -min(sum).
Score 1 if m < compliance, 0.5 if m < violation, else 0.
"""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np
import shapely

from cafe_ad.sim.metrics.registry import MetricValue, register


def baseline_progress(lane: Sequence[Optional[str]], arc: np.ndarray) -> np.ndarray:
    """(T,) per-frame progress from each frame's object id (None: no object) and arc length on it."""
    arc = np.asarray(arc, dtype=np.float64)
    valid = np.array([l is not None for l in lane])
    vidx = np.flatnonzero(valid)
    out = np.zeros(len(lane))
    if len(vidx) == 0:
        return out
    ids = np.array([lane[i] for i in vidx], dtype=object)
    same_as_prev = np.zeros(len(vidx), dtype=bool)
    same_as_prev[1:] = ids[1:] == ids[:-1]
    # frame 0 with an object starts "set" (the devkit seeds prev id with it)
    is_set = same_as_prev.copy()
    is_set[0] = vidx[0] == 0
    counts = np.zeros(len(vidx), dtype=bool)
    counts[1:] = same_as_prev[1:] & is_set[:-1]
    d = np.zeros(len(vidx))
    d[1:] = arc[vidx[1:]] - arc[vidx[:-1]]
    out[vidx] = np.where(counts, d, 0.0)
    return out


def max_backward_progress(progress: np.ndarray, n_frames: int) -> float:
    """-min over frames of the sum over the window [k - n, k] (>= 0 since frame 0's sum is 0)."""
    c = np.concatenate([[0.0], np.cumsum(progress)])
    k = np.arange(len(progress))
    window = c[k + 1] - c[np.maximum(0, k - n_frames)]
    return float(max(0.0, -window.min()))


def direction_score(backward_m: float, compliance_m: float, violation_m: float) -> float:
    return 1.0 if backward_m < compliance_m else 0.5 if backward_m < violation_m else 0.0


@register("driving_direction_compliance")
def driving_direction_compliance(ctx) -> MetricValue:
    route = ctx.lanes.center_route
    first = [objs[0] if objs else None for objs in route]
    arc = np.zeros(len(first))
    have = [i for i, l in enumerate(first) if l is not None]
    if have:
        lines = np.array([ctx.index.baseline(first[i]) for i in have], dtype=object)
        arc[have] = shapely.line_locate_point(lines, shapely.points(ctx.ego.center_xy[have]))
    cfg = ctx.cfg.direction
    n = int(cfg.time_horizon_s / ctx.ego.mean_dt_s + 1e-9)
    backward = max_backward_progress(baseline_progress(first, arc), n)
    return MetricValue(
        direction_score(backward, cfg.compliance_threshold_m, cfg.violation_threshold_m),
        True,
        {"max_backward_progress_m": backward},
    )
