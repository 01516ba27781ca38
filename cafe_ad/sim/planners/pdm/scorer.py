"""The proposal scorer (tuplan ``PDMScorer``; PLUTO's ``TrajectoryEvaluator`` through the config),
vectorized over proposals, time and objects.

    score = prod(multipliers) x sum(w_k s_k) / sum(w_k)

Multipliers: no at-fault collision (0 agents, ``static_collision_score`` static objects, 0 red
lights if ``red_light_collision``; min over hits), drivable area (a corner outside every lane /
connector / car park at any step -> 0), driving direction (oncoming distance -> 1 / 0.5 / 0;
reversing -> 0 if enabled); PLUTO's extra x0.5 for uncomfortable / low speed score.
Weighted: progress along the centreline (normalised by the best), TTC (constant-velocity
look-ahead), speed limit, comfort. The collision classification is nuPlan's (closed-loop §2.1).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
import shapely

from cafe_ad.geometry import boxes_overlap
from cafe_ad.sim.planners.boxes import front_edges, relative_angle, translate
from cafe_ad.sim.planners.config import ScorerConfig
from cafe_ad.sim.planners.path import PathArray
from cafe_ad.sim.planners.pdm.comfort import is_comfortable
from cafe_ad.sim.planners.pdm.forecast import Forecast
from cafe_ad.sim.planners.pdm.map_index import DrivableIndex
from cafe_ad.sim.state import EgoStateArray

N_CORNERS = 4
CENTER = N_CORNERS  # query point index of the box centre after the 4 corners


class Multiplier(enum.IntEnum):
    NO_COLLISION = 0
    DRIVABLE_AREA = 1
    DRIVING_DIRECTION = 2


class Weighted(enum.IntEnum):
    PROGRESS = 0
    TTC = 1
    SPEED_LIMIT = 2
    COMFORT = 3


@dataclass(frozen=True)
class EgoAreas:
    """Per proposal and step (P, T) bool / float: where the ego box is."""

    multiple_lanes: np.ndarray
    non_drivable: np.ndarray
    oncoming: np.ndarray
    in_intersection: np.ndarray
    speed_limit: np.ndarray  # (P, T) float64 m/s at the centre (max over lanes), NaN unknown


@dataclass(frozen=True)
class ScoreResult:
    """Scores of P proposals.

    Attributes:
        score: (P,) final score in [0, 1].
        multipliers: (P, len(Multiplier)); weighted: (P, len(Weighted)).
        collision_time_s: (P,) time of the first at-fault collision, inf if none.
        ttc_time_s: (P,) time of the first TTC infraction, inf if none.
        progress_m: (P,) raw centreline progress.
    """

    score: np.ndarray
    multipliers: np.ndarray
    weighted: np.ndarray
    collision_time_s: np.ndarray
    ttc_time_s: np.ndarray
    progress_m: np.ndarray


def ego_areas(
    corners: np.ndarray, center: np.ndarray, rear: np.ndarray, index: DrivableIndex, route_mask: np.ndarray
) -> EgoAreas:
    """Areas of (P, T, 4, 2) corners and (P, T, 2) centres (tuplan ``_calculate_ego_area``)."""
    P, T = center.shape[:2]
    pts = np.concatenate([corners, center[:, :, None]], axis=2).reshape(-1, 2)  # (P*T*5, 2)
    hits = index.hits(pts)
    frame, which, poly = hits.point // (N_CORNERS + 1), hits.point % (N_CORNERS + 1), hits.polygon
    n = P * T
    is_corner = which < N_CORNERS
    corner_hit = np.zeros(n * (N_CORNERS + 1), dtype=bool)
    corner_hit[hits.point[is_corner]] = True
    non_drivable = ~corner_hit.reshape(n, N_CORNERS + 1)[:, :N_CORNERS].all(axis=1)
    # distinct (frame, polygon) pairs holding a corner, as one int64 key (a 1-D unique is much
    # cheaper than unique(axis=0) on the stacked pairs; the same pairs and counts)
    n_geom = len(index.ids)
    keys, counts = np.unique(frame[is_corner].astype(np.int64) * n_geom + poly[is_corner], return_counts=True)
    pair_frame = keys // n_geom
    n_polys = np.bincount(pair_frame, minlength=n) if len(keys) else np.zeros(n, int)
    single = np.zeros(n, dtype=bool)
    if len(keys):
        single[pair_frame[counts == N_CORNERS]] = True
    multiple = (n_polys > 1) & ~single
    at_center = ~is_corner
    on_route = np.zeros(n, dtype=bool)
    on_route[frame[at_center & route_mask[poly]]] = True
    limit = np.full(n, np.nan)
    lanes = at_center & ~np.isnan(index.speed_limit[poly])
    np.fmax.at(limit, frame[lanes], index.speed_limit[poly[lanes]])
    shape = (P, T)
    return EgoAreas(
        multiple.reshape(shape),
        non_drivable.reshape(shape),
        (~on_route).reshape(shape),
        index.in_intersection(rear.reshape(-1, 2)).reshape(shape),
        limit.reshape(shape),
    )


def _at_fault(
    states: EgoStateArray,
    corners: np.ndarray,
    areas: EgoAreas,
    forecast: Forecast,
    map_idx: np.ndarray,
    cfg: ScorerConfig,
) -> np.ndarray:
    """(P, T, N) bool at-fault overlaps (nuPlan classification at every overlapping step)."""
    obj = forecast.corners()[map_idx]  # (T, N, 4, 2)
    overlap = boxes_overlap(corners[:, :, None], obj[None])  # (P, T, N)
    if not overlap.any():
        return overlap
    # classify only the overlapping (proposal, step, object) triples: a few of P x T x N
    p, t, n = np.nonzero(overlap)
    k = map_idx[t]
    ego_stopped = states.speed[p, t] <= cfg.stopped_speed_mps
    track_stopped = ~forecast.is_agent[n] | (forecast.speed[k, n] <= cfg.stopped_speed_mps)
    obj_center = np.stack([forecast.x[k, n], forecast.y[k, n]], axis=-1)
    rear = np.stack([states.x[p, t], states.y[p, t]], axis=-1)
    behind = relative_angle(rear, states.heading[p, t], obj_center) > cfg.behind_angle_rad
    front = boxes_overlap(front_edges(corners[p, t]), obj[t, n])
    lateral_fault = (areas.multiple_lanes | areas.non_drivable)[p, t]
    fault = np.zeros_like(overlap)
    fault[p, t, n] = ~ego_stopped & (track_stopped | (~behind & (front | lateral_fault)))
    return fault


def _first_time(mask: np.ndarray, dt: float) -> np.ndarray:
    """(P,) time of the first True along axis 1 of (P, T, ...) masks, inf if none."""
    any_t = mask.reshape(mask.shape[0], mask.shape[1], -1).any(axis=-1)
    first = np.argmax(any_t, axis=1)
    return np.where(any_t.any(axis=1), first * dt, np.inf)


def _driving_direction(center: np.ndarray, oncoming: np.ndarray, vx: np.ndarray, cfg: ScorerConfig) -> np.ndarray:
    step = np.linalg.norm(np.diff(center, axis=1), axis=-1)  # (P, T-1)
    on = oncoming[:, 1:]
    step = np.where(on, step, 0.0)
    if cfg.direction_per_segment:  # sum per contiguous oncoming segment, keep the worst
        seg_id = np.cumsum(~on, axis=1)
        P = step.shape[0]
        keys = seg_id + (np.arange(P)[:, None] * (step.shape[1] + 1))
        sums = np.bincount(keys.reshape(-1), weights=step.reshape(-1), minlength=P * (step.shape[1] + 1))
        worst = sums.reshape(P, -1).max(axis=1)
    else:
        worst = step.sum(axis=1)
    score = np.where(worst < cfg.direction_compliance_m, 1.0, np.where(worst < cfg.direction_violation_m, 0.5, 0.0))
    if cfg.reverse_max_frames >= 0:
        score = np.where((vx < 0.0).sum(axis=1) > cfg.reverse_max_frames, 0.0, score)
    return score


def _ttc(
    states: EgoStateArray, corners: np.ndarray, areas: EgoAreas, forecast: Forecast, dt: float, cfg: ScorerConfig
) -> np.ndarray:
    """(P,) time of the first TTC infraction (inf if none)."""
    P, T = states.shape
    if forecast.num_objects == 0:
        return np.full(P, np.inf)
    direction = np.stack([np.cos(states.heading), np.sin(states.heading)], axis=-1) * states.speed[..., None]
    moving = states.speed >= cfg.ttc_stopped_speed_mps
    rear = np.stack([states.x, states.y], axis=-1)[:, :, None]
    relaxed = (areas.multiple_lanes | areas.non_drivable | areas.in_intersection)[:, :, None]
    hit = np.zeros((P, T), dtype=bool)
    steps = np.arange(T)
    for f in cfg.ttc_future_steps:  # 4 look-ahead offsets
        m = forecast.map_index(steps + f, dt)
        moved = translate(corners, direction * f * dt)
        overlap = boxes_overlap(moved[:, :, None], forecast.corners()[m][None])
        # the angle test only where boxes overlap (a few pairs of P x T x N)
        p, t, n = np.nonzero(overlap & moving[:, :, None])
        if not len(p):
            continue
        center = np.stack([forecast.x[m[t], n], forecast.y[m[t], n]], axis=-1)
        ang = relative_angle(rear[p, t, 0], states.heading[p, t], center)
        relevant = ((ang < cfg.ahead_angle_rad) | relaxed[p, t, 0]) & (ang <= cfg.behind_angle_rad)
        hit[p[relevant], t[relevant]] = True
    first = np.argmax(hit, axis=1)
    return np.where(hit.any(axis=1), first * dt, np.inf)


def score_proposals(
    states: EgoStateArray,
    forecast: Forecast,
    index: DrivableIndex,
    route_mask: np.ndarray,
    centerline: PathArray | None,
    dt_s: float,
    cfg: ScorerConfig,
) -> ScoreResult:
    """Score (P, T) simulated states (column 0 = now) against the forecast (see the module doc)."""
    P, T = states.shape
    corners = states.corners()
    cx, cy, _ = states.center()
    center = np.stack([cx, cy], axis=-1)
    rear = np.stack([states.x, states.y], axis=-1)
    areas = ego_areas(corners, center, rear, index, route_mask)
    map_idx = forecast.map_index(np.arange(T), dt_s)

    mult = np.ones((P, len(Multiplier)))
    fault = _at_fault(states, corners, areas, forecast, map_idx, cfg)
    hit_agent = (fault & forecast.is_agent[None, None]).any(axis=(1, 2))
    hit_static = (fault & ~forecast.is_agent[None, None]).any(axis=(1, 2))
    coll_time = _first_time(fault, dt_s) if forecast.num_objects else np.full(P, np.inf)
    mult[:, Multiplier.NO_COLLISION] = np.where(hit_agent, 0.0, np.where(hit_static, cfg.static_collision_score, 1.0))
    if cfg.red_light_collision and len(forecast.red_light_polygons):
        tree = shapely.STRtree(forecast.red_light_polygons)
        flat, _ = tree.query(states.footprints().reshape(-1), predicate="intersects")
        red = np.zeros(P * T, dtype=bool)
        red[flat] = True
        red = red.reshape(P, T)
        mult[red.any(axis=1), Multiplier.NO_COLLISION] = 0.0
        coll_time = np.minimum(coll_time, _first_time(red, dt_s))
    mult[:, Multiplier.DRIVABLE_AREA] = np.where(areas.non_drivable.any(axis=1), 0.0, 1.0)
    mult[:, Multiplier.DRIVING_DIRECTION] = _driving_direction(center, areas.oncoming, states.vx, cfg)

    weighted = np.zeros((P, len(Weighted)))
    ttc_time = _ttc(states, corners, areas, forecast, dt_s, cfg)
    weighted[:, Weighted.TTC] = np.isinf(ttc_time).astype(float)
    over = np.where(np.isnan(areas.speed_limit), 0.0, np.maximum(states.speed - np.nan_to_num(areas.speed_limit), 0.0))
    weighted[:, Weighted.SPEED_LIMIT] = np.clip(1.0 - over.sum(axis=1) / (cfg.max_overspeed_mps * T), 0.0, None)
    weighted[:, Weighted.COMFORT] = is_comfortable(states, dt_s, cfg.comfort).astype(float)

    product = mult.prod(axis=1)
    product *= np.where(weighted[:, Weighted.COMFORT] == 0.0, cfg.uncomfortable_multiplier, 1.0)
    product *= np.where(
        weighted[:, Weighted.SPEED_LIMIT] < cfg.low_speed_score_threshold, cfg.low_speed_score_multiplier, 1.0
    )
    if centerline is not None:
        s = centerline.project(center[:, [0, -1]].reshape(-1, 2)).reshape(P, 2)
        raw = np.maximum(s[:, 1] - s[:, 0], 0.0)
    else:
        raw = np.zeros(P)
    scaled = raw * product
    best = scaled.max() if P else 0.0
    if best > cfg.progress_min_m:
        weighted[:, Weighted.PROGRESS] = np.where(raw < cfg.progress_min_m, 0.0, scaled / best)
    else:
        weighted[:, Weighted.PROGRESS] = (product > 0.0).astype(float)
    w = np.array([cfg.weight_progress, cfg.weight_ttc, cfg.weight_speed_limit, cfg.weight_comfort])
    score = product * (weighted @ w) / w.sum()
    return ScoreResult(score, mult, weighted, coll_time, ttc_time, raw)
