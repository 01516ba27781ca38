"""Curation descriptors of tagged frames: pure, vectorized numpy over all frames of a log at once.

Inputs are struct-of-arrays: ``F`` tagged frames (the ego state at each) and ``N`` object boxes,
each carrying ``frame`` in [0, F). Distances are measured between box centres; the ego box centre
is the rear axle moved ``EGO_REAR_AXLE_TO_CENTER_M`` forward along the heading.

The lead vehicle is the nearest vehicle whose centre lies ahead of the ego centre inside a straight
corridor ``|y_ego| <= lead_corridor_half_width_m`` along the ego heading. Its gap is bumper to
bumper along the heading: ``x_ego - EGO_LENGTH_M / 2 - length / 2`` (so a vehicle 20 m ahead
centre-to-centre has a gap of ``20 - 2.588 - length / 2``). A straight corridor is exact on
straight roads and an approximation in curves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cafe_ad.geometry import to_ego_frame
from cafe_ad.nuplan.schema import TrackedObjectType
from cafe_ad.nuplan.vehicle import PACIFICA
from cafe_ad.scenarios.config import DescriptorConfig

EGO_LENGTH_M = PACIFICA.length
EGO_REAR_AXLE_TO_CENTER_M = PACIFICA.rear_axle_to_center

STATIC_CATEGORIES = (
    TrackedObjectType.TRAFFIC_CONE,
    TrackedObjectType.BARRIER,
    TrackedObjectType.CZONE_SIGN,
    TrackedObjectType.GENERIC_OBJECT,
)
_NUM_CATEGORIES = max(int(c) for c in TrackedObjectType) + 1


@dataclass(frozen=True)
class ObjectDescriptors:
    """Object-based descriptors of F frames.

    Attributes (all shape (F,)):
        num_vehicles, num_pedestrians, num_cyclists, num_static: int32 counts within radius_m.
        has_lead: bool, a lead vehicle is present (see the module docstring).
        lead_gap_m: float64 bumper-to-bumper gap to the lead vehicle, NaN without one.
        lead_speed_mps: float64 speed of the lead vehicle (global velocity magnitude), NaN without one.
    """

    num_vehicles: np.ndarray
    num_pedestrians: np.ndarray
    num_cyclists: np.ndarray
    num_static: np.ndarray
    has_lead: np.ndarray
    lead_gap_m: np.ndarray
    lead_speed_mps: np.ndarray


def ego_centre(x: np.ndarray, y: np.ndarray, heading: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rear-axle pose (F,) -> ego box centre (x, y), global m."""
    return (x + EGO_REAR_AXLE_TO_CENTER_M * np.cos(heading), y + EGO_REAR_AXLE_TO_CENTER_M * np.sin(heading))


def object_descriptors(
    ego_x: np.ndarray,
    ego_y: np.ndarray,
    ego_heading: np.ndarray,
    frame: np.ndarray,
    category: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    length: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    cfg: DescriptorConfig,
) -> ObjectDescriptors:
    """Counts near the ego and the lead vehicle for F frames (ego rear-axle poses) and N boxes."""
    num_frames = len(ego_x)
    cx, cy = ego_centre(
        np.asarray(ego_x, np.float64), np.asarray(ego_y, np.float64), np.asarray(ego_heading, np.float64)
    )
    frame = np.asarray(frame, np.int64)
    category = np.asarray(category, np.int64)
    lx, ly = to_ego_frame(
        np.asarray(x, np.float64),
        np.asarray(y, np.float64),
        cx[frame],
        cy[frame],
        np.asarray(ego_heading, np.float64)[frame],
    )

    near = np.hypot(lx, ly) <= cfg.radius_m
    counts = np.bincount(
        frame[near] * _NUM_CATEGORIES + category[near], minlength=num_frames * _NUM_CATEGORIES
    ).reshape(num_frames, _NUM_CATEGORIES)
    static = counts[:, [int(c) for c in STATIC_CATEGORIES]].sum(axis=1)

    gap = lx - 0.5 * EGO_LENGTH_M - 0.5 * np.asarray(length, np.float64)
    lead = (
        (category == TrackedObjectType.VEHICLE)
        & (lx > 0.0)
        & (np.abs(ly) <= cfg.lead_corridor_half_width_m)
        & (gap <= cfg.lead_max_gap_m)
    )
    lead_gap = np.full(num_frames, np.nan)
    lead_speed = np.full(num_frames, np.nan)
    idx = np.flatnonzero(lead)
    if idx.size:
        # Nearest per frame: sort by (frame, gap) and keep the first row of every frame.
        order = idx[np.lexsort((gap[idx], frame[idx]))]
        first = order[np.r_[True, frame[order][1:] != frame[order][:-1]]]
        lead_gap[frame[first]] = gap[first]
        lead_speed[frame[first]] = np.hypot(np.asarray(vx, np.float64)[first], np.asarray(vy, np.float64)[first])
    return ObjectDescriptors(
        num_vehicles=counts[:, TrackedObjectType.VEHICLE].astype(np.int32),
        num_pedestrians=counts[:, TrackedObjectType.PEDESTRIAN].astype(np.int32),
        num_cyclists=counts[:, TrackedObjectType.BICYCLE].astype(np.int32),
        num_static=static.astype(np.int32),
        has_lead=~np.isnan(lead_gap),
        lead_gap_m=lead_gap,
        lead_speed_mps=lead_speed,
    )


def future_displacement(
    timestamp_us: np.ndarray, x: np.ndarray, y: np.ndarray, frame_index: np.ndarray, horizon_s: float
) -> np.ndarray:
    """Straight-line displacement (m) from each frame to the pose ``horizon_s`` later.

    ``timestamp_us``, ``x``, ``y``: (T,) the log's whole ego track, sorted by time; ``frame_index``:
    (F,) rows of the tagged frames. Near the end of a log the last pose is used (a shorter horizon).
    """
    later = _pose_after(timestamp_us, frame_index, horizon_s)
    return np.hypot(x[later] - x[frame_index], y[later] - y[frame_index])


def future_lateral(
    timestamp_us: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    heading: np.ndarray,
    frame_index: np.ndarray,
    horizon_s: float,
) -> np.ndarray:
    """Signed lateral offset (m, + left) of the pose ``horizon_s`` later, in each frame's ego frame.

    How far the expert's future ends to the side: turns and lane changes give large values, lane
    following small ones. Arguments as ``future_displacement``, plus ``heading`` (T,) rad.
    """
    later = _pose_after(timestamp_us, frame_index, horizon_s)
    h = np.asarray(heading, np.float64)[frame_index]
    dx, dy = x[later] - x[frame_index], y[later] - y[frame_index]
    return -np.sin(h) * dx + np.cos(h) * dy


def _pose_after(timestamp_us: np.ndarray, frame_index: np.ndarray, horizon_s: float) -> np.ndarray:
    """(F,) row of the last pose at most ``horizon_s`` after each frame (the log's last near its end)."""
    ts = np.asarray(timestamp_us, np.int64)
    target = ts[frame_index] + int(round(horizon_s * 1e6))
    return np.clip(np.searchsorted(ts, target, side="right") - 1, 0, len(ts) - 1)


def arc_length(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(T,) cumulative path length (m) of a polyline, 0 at the first point."""
    return np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])


def next_true_index(mask: np.ndarray) -> np.ndarray:
    """(T,) for every i the smallest j >= i with mask[j], or T when none (reverse running minimum)."""
    n = len(mask)
    idx = np.where(mask, np.arange(n), n)
    return np.minimum.accumulate(idx[::-1])[::-1]


@dataclass(frozen=True)
class RouteDescriptors:
    """Route-ahead descriptors of F frames.

    Attributes (shape (F,)):
        light_status: int8 TrafficLightStatusType of the next signalised connector on the path,
            UNKNOWN (3) when none within the lookahead, no map, or no status at the frame.
        light_connector_id: int64 its lane_connectors fid, -1 when none.
        intersection_distance_m: float64 arc length to the next intersection entry (0 inside one),
            NaN when none within the horizon.
    """

    light_status: np.ndarray
    light_connector_id: np.ndarray
    intersection_distance_m: np.ndarray


def route_descriptors(
    path_s: np.ndarray,
    in_intersection: np.ndarray,
    pose_connector: np.ndarray,
    frame_index: np.ndarray,
    light_frame: np.ndarray,
    light_connector: np.ndarray,
    light_status: np.ndarray,
    cfg: DescriptorConfig,
    unknown_status: int,
) -> RouteDescriptors:
    """Combine the expert's path through intersections with the light statuses at the frames.

    The route ahead of a frame is the path the expert actually drives from it (the log's later
    poses), so "the connector the route takes next" is the connector of the next intersection
    traversal on that path, and a frame inside an intersection refers to the traversal it is in.

    Args:
        path_s: (T,) arc length of the expert path over the whole log (m).
        in_intersection: (T,) bool, the pose lies inside an intersection polygon.
        pose_connector: (T,) int64, the lane connector of the traversal a pose belongs to
            (constant over one run of in-intersection poses), -1 outside or unknown.
        frame_index: (F,) rows of the tagged frames in the path.
        light_frame, light_connector, light_status: (L,) statuses at the tagged frames
            (``light_frame`` in [0, F)).
        unknown_status: the status value written where none applies (TrafficLightStatusType.UNKNOWN).
    """
    num_frames = len(frame_index)
    t = len(path_s)
    inside = np.asarray(in_intersection, bool)
    run_start = inside & ~np.r_[False, inside[:-1]]
    nxt = next_true_index(run_start)
    prev_start = np.maximum.accumulate(np.where(run_start, np.arange(t), -1))
    here = inside[frame_index]
    target = np.where(here, prev_start[frame_index], nxt[frame_index])
    has = target < t
    safe = np.where(has, target, 0)
    dist = np.where(here, 0.0, np.where(has, path_s[safe] - path_s[frame_index], np.nan))
    intersection_distance = np.where(has & (dist <= cfg.intersection_horizon_m), dist, np.nan)

    connector = np.where(has & (dist <= cfg.light_lookahead_m), np.asarray(pose_connector, np.int64)[safe], -1)
    status = np.full(num_frames, unknown_status, np.int8)
    if len(light_frame):
        # The status row of (frame, chosen connector), when the log has one.
        lf = np.asarray(light_frame, np.int64)
        hit = (connector[lf] >= 0) & (connector[lf] == np.asarray(light_connector, np.int64))
        status[lf[hit]] = np.asarray(light_status, np.int8)[hit]
    return RouteDescriptors(status, connector.astype(np.int64), intersection_distance)
