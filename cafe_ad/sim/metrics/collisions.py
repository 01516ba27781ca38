"""no_ego_at_fault_collisions (multiplier) and the unscored collision counts.

nuplan-devkit ``no_ego_at_fault_collisions.py`` (reference §2.1):

- a collision is the ego box overlapping a track box; each track counts once, at its first
  contact frame, and is ignored afterwards (here and in TTC);
- the contact is classified by the first rule that applies: ego stopped -> STOPPED_EGO; track
  static or stopped -> STOPPED_TRACK; track centre behind the rear axle (> 150°) -> ACTIVE_REAR;
  ego front edge touches the track -> ACTIVE_FRONT; else ACTIVE_LATERAL;
- STOPPED_TRACK and ACTIVE_FRONT are at fault, ACTIVE_LATERAL only when the ego corners are not
  in a common or connected lane at that frame;
- score = 1 without at-fault collisions, else prod_g max(0, 1 - n_g / (max_violations_g + 1)).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from cafe_ad.geometry import Corner, polygons_overlap
from cafe_ad.nuplan.schema import TrackedObjectType as T
from cafe_ad.sim.metrics.config import CollisionConfig
from cafe_ad.sim.metrics.geometry import bearing_angle
from cafe_ad.sim.metrics.inputs import EgoTrace, TrackFrames
from cafe_ad.sim.metrics.registry import MetricValue, register


class CollisionType(enum.IntEnum):
    """The devkit's CollisionType (``metrics/utils/collision_utils.py``), its names and numbers.

    The numbers are not the classification order: ``classify`` tests stopped ego, stopped track,
    rear (ACTIVE_REAR = 3) before front (ACTIVE_FRONT = 2), as the devkit's ``_get_collision_type``.
    """

    STOPPED_EGO = 0
    STOPPED_TRACK = 1
    ACTIVE_FRONT = 2
    ACTIVE_REAR = 3
    ACTIVE_LATERAL = 4


class CollisionGroup(enum.IntEnum):
    """Track groups of the score (``get_fault_type_statistics``); NONE is never counted."""

    NONE = -1
    VRU = 0
    VEHICLE = 1
    OBJECT = 2


GROUP_OF_TYPE = {
    T.VEHICLE: CollisionGroup.VEHICLE,
    T.PEDESTRIAN: CollisionGroup.VRU,
    T.BICYCLE: CollisionGroup.VRU,
    T.TRAFFIC_CONE: CollisionGroup.OBJECT,
    T.BARRIER: CollisionGroup.OBJECT,
    T.CZONE_SIGN: CollisionGroup.OBJECT,
    T.GENERIC_OBJECT: CollisionGroup.OBJECT,
}
_GROUP_LUT = np.full(max(int(t) for t in T) + 1, int(CollisionGroup.NONE), dtype=np.int64)
for _t, _g in GROUP_OF_TYPE.items():
    _GROUP_LUT[int(_t)] = int(_g)


@dataclass(frozen=True)
class Collisions:
    """First contacts of one scenario, C rows sorted by frame then track.

    Attributes:
        row: (C,) int64, row into TrackFrames. frame, track_id: (C,) int64.
        group: (C,) int64 CollisionGroup. kind: (C,) int64 CollisionType. at_fault: (C,) bool.
        at_fault_frames: (T,) bool, frames holding an at-fault collision.
    """

    row: np.ndarray
    frame: np.ndarray
    track_id: np.ndarray
    group: np.ndarray
    kind: np.ndarray
    at_fault: np.ndarray
    at_fault_frames: np.ndarray

    def first_contact_frame(self, track_id: np.ndarray) -> np.ndarray:
        """(N,) int64 first contact frame of each given track id (int64 max if it never collides)."""
        never = np.iinfo(np.int64).max
        if not len(self.track_id):
            return np.full(len(track_id), never, dtype=np.int64)
        lut = np.full(int(max(self.track_id.max(), np.max(track_id, initial=0))) + 1, never, dtype=np.int64)
        lut[self.track_id] = self.frame
        return lut[np.asarray(track_id, dtype=np.int64)]


def classify(ego: EgoTrace, tracks: TrackFrames, rows: np.ndarray, cfg: CollisionConfig) -> np.ndarray:
    """(C,) CollisionType of contacts at the given track rows (at their frames)."""
    f = tracks.frame[rows]
    ego_stopped = ego.speed[f] <= cfg.stopped_speed_mps
    track_stopped = ~tracks.is_agent[rows] | (tracks.speed[rows] <= cfg.stopped_speed_mps)
    behind = bearing_angle(ego.x[f], ego.y[f], ego.heading[f], tracks.x[rows], tracks.y[rows]) > np.deg2rad(
        cfg.behind_angle_deg
    )
    front_edge = ego.corners[f][:, [Corner.FRONT_LEFT, Corner.FRONT_RIGHT], :]
    front = polygons_overlap(front_edge, tracks.corners[rows])
    return np.select(
        [ego_stopped, track_stopped, behind, front],
        [CollisionType.STOPPED_EGO, CollisionType.STOPPED_TRACK, CollisionType.ACTIVE_REAR, CollisionType.ACTIVE_FRONT],
        default=CollisionType.ACTIVE_LATERAL,
    ).astype(np.int64)


def find_collisions(
    ego: EgoTrace, tracks: TrackFrames, in_common_or_connected: np.ndarray, cfg: CollisionConfig
) -> Collisions:
    """Detect, de-duplicate, classify and attribute every collision of a scenario."""
    hit = polygons_overlap(ego.corners[tracks.frame], tracks.corners) if len(tracks) else np.zeros(0, bool)
    rows = np.flatnonzero(hit)
    order = np.lexsort((tracks.frame[rows], tracks.track_id[rows]))
    rows = rows[order]
    first = np.ones(len(rows), dtype=bool)
    first[1:] = tracks.track_id[rows][1:] != tracks.track_id[rows][:-1]
    rows = rows[first]
    rows = rows[np.lexsort((tracks.track_id[rows], tracks.frame[rows]))]
    kind = classify(ego, tracks, rows, cfg)
    frame = tracks.frame[rows]
    lateral_fault = (kind == CollisionType.ACTIVE_LATERAL) & ~np.asarray(in_common_or_connected)[frame]
    at_fault = np.isin(kind, [CollisionType.STOPPED_TRACK, CollisionType.ACTIVE_FRONT]) | lateral_fault
    at_fault_frames = np.zeros(len(ego), dtype=bool)
    at_fault_frames[frame[at_fault]] = True
    return Collisions(
        rows, frame, tracks.track_id[rows], _GROUP_LUT[tracks.category[rows]], kind, at_fault, at_fault_frames
    )


def collision_score(n_vru: int, n_vehicle: int, n_object: int, cfg: CollisionConfig) -> float:
    """The devkit's product of per-group scores (1 when there is no at-fault collision)."""
    counts = np.array([n_vru, n_vehicle, n_object], dtype=np.float64)
    if counts.sum() == 0:
        return 1.0
    limits = np.array([cfg.max_violations_vru, cfg.max_violations_vehicle, cfg.max_violations_object], dtype=np.float64)
    return float(np.prod(np.maximum(0.0, 1.0 - counts / (limits + 1.0))))


def _group_counts(c: Collisions, mask: np.ndarray) -> dict[CollisionGroup, int]:
    return {
        g: int(np.sum(mask & (c.group == g)))
        for g in (CollisionGroup.VRU, CollisionGroup.VEHICLE, CollisionGroup.OBJECT)
    }


@register("no_ego_at_fault_collisions")
def no_ego_at_fault_collisions(ctx) -> MetricValue:
    c: Collisions = ctx.collisions
    n = _group_counts(c, c.at_fault)
    score = collision_score(
        n[CollisionGroup.VRU], n[CollisionGroup.VEHICLE], n[CollisionGroup.OBJECT], ctx.cfg.collisions
    )
    details = {f"at_fault_{g.name.lower()}": float(v) for g, v in n.items()}
    return MetricValue(score, True, details)


@register("ego_collisions", scored=False)
def ego_collisions(ctx) -> MetricValue:
    """Unscored: every first contact, by collision type and by group."""
    c: Collisions = ctx.collisions
    details = {f"n_{k.name.lower()}": float(np.sum(c.kind == k)) for k in CollisionType}
    details.update({f"n_{g.name.lower()}": float(v) for g, v in _group_counts(c, np.ones(len(c.kind), bool)).items()})
    details["n_total"] = float(len(c.kind))
    return MetricValue(None, True, details)
