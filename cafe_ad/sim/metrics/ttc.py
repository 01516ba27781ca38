"""time_to_collision_within_bound (weight 5), nuplan-devkit ``time_to_collision_within_bound.py``.

Per frame (reference §2.2):

- candidates: tracks not collided at or before this frame that are ahead (bearing < 30° from
  the rear axle) or, when the ego corners are not in a common/connected lane or the rear axle
  is in an intersection, not behind (bearing <= 150°);
- an at-fault collision frame has TTC 0; a stopped ego (speed <= 0.005) or no candidate gives inf;
- prefilter: the ego's and the track's boxes elongated over the horizon (length + speed * H,
  centred at half the displacement) must overlap;
- ego (centre, constant heading, its speed) and tracks (box heading, |v|, statics 0) move at
  constant velocity for t in ``np.arange(step, horizon, step)``; TTC is the first t with overlap.

Score 1 if TTC > least_min_ttc at every frame, else 0.
"""

from __future__ import annotations

import numpy as np

from cafe_ad.geometry import centred_box_corners, polygons_overlap
from cafe_ad.sim.metrics.collisions import Collisions
from cafe_ad.sim.metrics.config import CollisionConfig, TTCConfig
from cafe_ad.sim.metrics.geometry import bearing_angle
from cafe_ad.sim.metrics.inputs import EgoTrace, TrackFrames
from cafe_ad.sim.metrics.registry import MetricValue, register


def candidate_rows(
    ego: EgoTrace,
    tracks: TrackFrames,
    collisions: Collisions,
    in_common: np.ndarray,
    in_intersection: np.ndarray,
    cfg: CollisionConfig,
) -> np.ndarray:
    """(N,) bool: is each track row a TTC candidate at its frame."""
    f = tracks.frame
    not_collided = collisions.first_contact_frame(tracks.track_id) > f
    angle = bearing_angle(ego.x[f], ego.y[f], ego.heading[f], tracks.x, tracks.y)
    ahead = angle < np.deg2rad(cfg.ahead_angle_deg)
    not_behind = angle <= np.deg2rad(cfg.behind_angle_deg)
    lateral_too = ~np.asarray(in_common)[f] | np.asarray(in_intersection)[f]
    return not_collided & (ahead | (lateral_too & not_behind))


def _elongated(x, y, heading, length, width, speed, cfg: TTCConfig) -> np.ndarray:
    travel = speed * cfg.time_horizon_s
    return centred_box_corners(
        x + 0.5 * travel * np.cos(heading), y + 0.5 * travel * np.sin(heading), heading, length + travel, width
    )


def time_to_collision(
    ego: EgoTrace, tracks: TrackFrames, candidates: np.ndarray, at_fault_frames: np.ndarray, cfg: TTCConfig
) -> np.ndarray:
    """(T,) float64 TTC per frame in s (inf: none within the horizon)."""
    ttc = np.full(len(ego), np.inf)
    f_all = tracks.frame
    moving = ego.speed > cfg.stopped_speed_mps
    rows = np.flatnonzero(candidates & moving[f_all] & ~np.asarray(at_fault_frames)[f_all])
    if len(rows):
        f = f_all[rows]
        c = ego.center_xy[f]
        v = ego.speed[f]
        ego_long = _elongated(c[:, 0], c[:, 1], ego.heading[f], ego.length, ego.width, v, cfg)
        trk_long = _elongated(
            tracks.x[rows],
            tracks.y[rows],
            tracks.heading[rows],
            tracks.length[rows],
            tracks.width[rows],
            tracks.speed[rows],
            cfg,
        )
        rows = rows[polygons_overlap(ego_long, trk_long)]
    if len(rows):
        f = f_all[rows]
        steps = np.arange(cfg.time_step_s, cfg.time_horizon_s, cfg.time_step_s)  # devkit's exact steps
        h_e, h_t = ego.heading[f], tracks.heading[rows]
        d_ego = (ego.speed[f][:, None] * steps)[..., None] * np.stack([np.cos(h_e), np.sin(h_e)], -1)[:, None, :]
        d_trk = (tracks.speed[rows][:, None] * steps)[..., None] * np.stack([np.cos(h_t), np.sin(h_t)], -1)[:, None, :]
        ego_boxes = ego.corners[f][:, None] + d_ego[:, :, None, :]  # (R, S, 4, 2)
        trk_boxes = tracks.corners[rows][:, None] + d_trk[:, :, None, :]
        hit = polygons_overlap(ego_boxes, trk_boxes)  # (R, S)
        any_hit = hit.any(axis=1)
        first_t = np.where(any_hit, steps[np.argmax(hit, axis=1)], np.inf)
        np.minimum.at(ttc, f, first_t)
    ttc[np.asarray(at_fault_frames, dtype=bool)] = 0.0
    return ttc


@register("time_to_collision_within_bound")
def time_to_collision_within_bound(ctx) -> MetricValue:
    lanes = ctx.lanes
    cand = candidate_rows(
        ctx.ego,
        ctx.tracks,
        ctx.collisions,
        lanes.in_common_or_connected,
        lanes.rear_axle_in_intersection,
        ctx.cfg.collisions,
    )
    ttc = time_to_collision(ctx.ego, ctx.tracks, cand, ctx.collisions.at_fault_frames, ctx.cfg.ttc)
    score = float(np.all(ttc > ctx.cfg.ttc.least_min_ttc_s))
    return MetricValue(score, True, {"min_ttc_s": float(ttc.min())})
