"""Typed struct-of-arrays results of the log reader.

Every container holds one numpy array per field, all of length N (one row per item). Token
fields are object arrays of lowercase hex ``str`` (None where the DB has NULL); floats are
float64 with NaN where the DB has NULL. Timestamps are int64 microseconds of the **lidar_pc**
row (the devkit never returns ego_pose.timestamp). "global" means the map's UTM frame.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import NamedTuple, Optional

import numpy as np


def _check_lengths(obj: object) -> None:
    lengths = {f.name: len(getattr(obj, f.name)) for f in fields(obj) if getattr(obj, f.name) is not None}
    if len(set(lengths.values())) > 1:
        raise ValueError(f"{type(obj).__name__}: fields differ in length: {lengths}")


@dataclass(frozen=True)
class LogInfo:
    """The single row of the ``log`` table.

    Attributes:
        token: log token (hex). timestamp_us: log start, µs. map_version: the map name
        (e.g. 'us-nv-las-vegas-strip'), which the devkit returns as ``map_name``.
    """

    token: str
    vehicle_name: Optional[str]
    date: Optional[str]
    timestamp_us: Optional[int]
    logfile: Optional[str]
    location: Optional[str]
    map_version: Optional[str]

    @property
    def map_name(self) -> Optional[str]:
        return self.map_version


@dataclass(frozen=True)
class SceneInfo:
    """One scene.

    Attributes:
        token: scene token. name: scene name (the 'valid scene' rule orders by it).
        goal: mission goal (x m, y m, heading rad) global, or None when the scene has no goal pose.
        roadblock_ids: route roadblock ids (GPKG lane_groups / lane_group_connectors fids as str).
    """

    token: str
    name: Optional[str]
    goal: Optional[tuple[float, float, float]]
    roadblock_ids: list[str]


@dataclass(frozen=True)
class EgoStates:
    """Ego rear-axle states at N lidar_pc frames, ordered by timestamp.

    Attributes:
        token: (N,) object, lidar_pc token of each frame.
        timestamp_us: (N,) int64, lidar_pc timestamp, µs.
        x, y: (N,) float64, rear-axle position, global m.
        heading: (N,) float64, rad CCW from +x, from the w-first ego_pose quaternion (pyquaternion yaw).
        vx, vy: (N,) float64, rear-axle velocity, ego-local m/s.
        ax, ay: (N,) float64, rear-axle acceleration, ego-local m/s².
        scene_token: (N,) object or None, the frame's scene (filled by bulk reads only).
    """

    token: np.ndarray
    timestamp_us: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    ax: np.ndarray
    ay: np.ndarray
    scene_token: Optional[np.ndarray] = None

    def __post_init__(self) -> None:
        _check_lengths(self)

    def __len__(self) -> int:
        return len(self.token)


@dataclass(frozen=True)
class TrackedObjects:
    """Object boxes at one or more frames, grouped by frame (frame order, then DB row order).

    Attributes:
        frame: (N,) int64, index of the row's frame in the requested token list.
        lidar_pc_token: (N,) object, the frame's lidar_pc token.
        timestamp_us: (N,) int64, the frame's lidar_pc timestamp, µs.
        token: (N,) object, lidar_box token. track_token: (N,) object, track token (stable id).
        category: (N,) int8, schema.TrackedObjectType value.
        x, y, z: (N,) float64, box centre, global m.
        heading: (N,) float64, box yaw, global rad (as stored, not wrapped).
        width, length, height: (N,) float64, box size, m.
        vx, vy: (N,) float64, velocity, global m/s; 0 for static objects (the devkit's
            StaticObject carries no velocity).
    """

    frame: np.ndarray
    lidar_pc_token: np.ndarray
    timestamp_us: np.ndarray
    token: np.ndarray
    track_token: np.ndarray
    category: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    heading: np.ndarray
    width: np.ndarray
    length: np.ndarray
    height: np.ndarray
    vx: np.ndarray
    vy: np.ndarray

    def __post_init__(self) -> None:
        _check_lengths(self)

    def __len__(self) -> int:
        return len(self.token)


@dataclass(frozen=True)
class TrafficLights:
    """Traffic-light statuses at one or more frames, grouped by frame.

    Attributes:
        frame: (N,) int64, index of the row's frame in the requested token list.
        lidar_pc_token: (N,) object. timestamp_us: (N,) int64, lidar_pc timestamp µs.
        lane_connector_id: (N,) int64, GPKG lane_connectors fid.
        status: (N,) int8, schema.TrafficLightStatusType (GREEN 0, YELLOW 1, RED 2, UNKNOWN 3).
    """

    frame: np.ndarray
    lidar_pc_token: np.ndarray
    timestamp_us: np.ndarray
    lane_connector_id: np.ndarray
    status: np.ndarray

    def __post_init__(self) -> None:
        _check_lengths(self)

    def __len__(self) -> int:
        return len(self.lane_connector_id)


@dataclass(frozen=True)
class ScenarioRows:
    """The scenario listing of get_scenarios_from_db, ordered by timestamp.

    Attributes:
        token: (N,) object, initial lidar_pc token. timestamp_us: (N,) int64, its timestamp µs.
        map_name: (N,) object, log.map_version.
        scenario_type: (N,) object, MAX(type) of the frame's tags, None when untagged (the
            devkit's builder then uses 'unknown'). Unknown type strings are kept as they are.
    """

    token: np.ndarray
    timestamp_us: np.ndarray
    map_name: np.ndarray
    scenario_type: np.ndarray

    def __post_init__(self) -> None:
        _check_lengths(self)

    def __len__(self) -> int:
        return len(self.token)

    @property
    def timestamp(self) -> np.ndarray:
        """Alias of ``timestamp_us`` (µs), the devkit's column name."""
        return self.timestamp_us


class TagRows(NamedTuple):
    """Every scenario_tag row (several per frame allowed), ordered by frame timestamp then type.

    Fields: lidar_pc_token (N,) object; type (N,) object str; agent_track_token (N,) object,
    None where the tag names no agent.
    """

    lidar_pc_token: np.ndarray
    type: np.ndarray
    agent_track_token: np.ndarray
