"""The one synthetic nuPlan log writer of the tests and benchmarks (on the project's LogWriter).

Each test world (tests/nuplan, tests/features, tests/sim, tests/scenarios) describes *what* its log
holds: ego arrays per frame, objects per box row, light statuses and tags; ``write_synthetic_log``
writes the tables. Tokens are ``derive_tokens(path.stem, table, range(n))`` for every table, so a
log's tokens depend only on its file name and row counts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Optional, Sequence

import numpy as np

from cafe_ad.constants import LOG_ROW_US
from cafe_ad.nuplan.log_writer import LogWriter, yaw_to_quaternion
from cafe_ad.nuplan.schema import CATEGORY_NAMES
from cafe_ad.nuplan.tokens import derive_tokens

FRAME_US = LOG_ROW_US  # 50 ms: 20 Hz lidar_pc frames
START_US = 1_600_000_000_000_000
MAP_NAME = "us-nv-las-vegas-strip"


@dataclass
class EgoRows:
    """Ego pose per frame (F,): global rear-axle x, y (m), heading (rad), ego-local v and a."""

    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    vx: np.ndarray
    vy: np.ndarray | float = 0.0
    ax: np.ndarray | float = 0.0
    ay: np.ndarray | float = 0.0


@dataclass
class TrackRows:
    """One row per object (track table): nuPlan category name and size (m)."""

    category: Sequence[str]
    width: Sequence[float]
    length: Sequence[float]
    height: Sequence[float]


@dataclass
class BoxRows:
    """One row per (frame, object) box: frame and track indices, global centre (m), size (m),
    global velocity (m/s) and yaw (rad)."""

    frame: np.ndarray
    track: np.ndarray
    x: Sequence[float]
    y: Sequence[float]
    yaw: Sequence[float]
    vx: Sequence[float]
    vy: Sequence[float]
    width: Sequence[float]
    length: Sequence[float]
    height: Sequence[float]
    z: Sequence[float] | None = None

    @classmethod
    def empty(cls) -> "BoxRows":
        e = np.zeros(0)
        return cls(np.zeros(0, np.int64), np.zeros(0, np.int64), e, e, e, e, e, e, e, e)


@dataclass(frozen=True)
class LightRows:
    """Traffic-light statuses: frame index, GPKG lane-connector fid and status string, per row."""

    frame: Sequence[int] = ()
    lane_connector_id: Sequence[int] = ()
    status: Sequence[str] = ()


@dataclass
class SceneRows:
    """Scenes: name, goal frame (or None) and roadblock ids per scene; ``of_frame`` (F,) the scene
    index of every frame."""

    names: Sequence[str]
    of_frame: np.ndarray
    goal_frame: Sequence[Optional[int]]
    roadblock_ids: Sequence[Sequence[str]]


@dataclass
class LogTokens:
    """The tokens written, for the tests to look rows up by."""

    log: str
    scenes: list[str]
    frames: list[str]
    poses: list[str]
    tracks: list[str]
    categories: dict[str, str] = field(default_factory=dict)


def write_synthetic_log(
    path: Path,
    *,
    ego: EgoRows,
    scenes: SceneRows,
    tracks: TrackRows,
    boxes: BoxRows,
    lights: LightRows | None = None,
    tags: Sequence[tuple[int, str, Optional[int]]] = (),
    start_us: int = START_US,
    ego_pose_lag_us: int = 0,
    map_version: str = MAP_NAME,
    vehicle_name: str = "v",
    category_descriptions: Mapping[str, str] | None = None,
    pc_filename: str = "{}.pcd",
) -> LogTokens:
    """Write a log at ``path``; ``tags`` are (frame, type, track index or None).

    ``ego_pose_lag_us`` shifts ego_pose timestamps from lidar_pc's, as in real logs;
    ``category_descriptions`` maps a category name to its description (None: LogWriter's).
    """
    ns, n = path.stem, len(ego.x)
    zeros = np.zeros(n)
    per_frame = lambda v: np.broadcast_to(np.asarray(v, np.float64), (n,))  # noqa: E731
    log_token, lidar_token = derive_tokens(ns, "log", [0])[0], derive_tokens(ns, "lidar", [0])[0]
    scene_tokens = derive_tokens(ns, "scene", range(len(scenes.names)))
    frames = derive_tokens(ns, "lidar_pc", range(n))
    poses = derive_tokens(ns, "ego_pose", range(n))
    cats = dict(zip(CATEGORY_NAMES, derive_tokens(ns, "category", range(len(CATEGORY_NAMES)))))
    track_tokens = derive_tokens(ns, "track", range(len(tracks.category)))
    ts = start_us + FRAME_US * np.arange(n, dtype=np.int64)
    qw, qx, qy, qz = yaw_to_quaternion(np.asarray(ego.heading, np.float64))
    nb = len(boxes.frame)
    frame_arr = np.array(frames, dtype=object)
    with LogWriter(path) as w:
        w.write_log(
            token=log_token,
            vehicle_name=vehicle_name,
            date="2021-09-01",
            timestamp=int(start_us),
            logfile=ns,
            location="las_vegas",
            map_version=map_version,
        )
        w.write_lidar(
            token=lidar_token,
            log_token=log_token,
            model="test",
            translation=[0.0, 0.0, 1.5],
            rotation=[1.0, 0.0, 0.0, 0.0],
        )
        w.write_categories(cats, None if category_descriptions is None else {c: category_descriptions[c] for c in cats})
        w.write_scenes(
            token=scene_tokens,
            log_token=log_token,
            name=list(scenes.names),
            goal_ego_pose_token=[None if g is None else poses[g] for g in scenes.goal_frame],
            roadblock_ids=[list(r) for r in scenes.roadblock_ids],
        )
        w.write_ego_poses(
            token=poses,
            timestamp=ts + ego_pose_lag_us,
            x=ego.x,
            y=ego.y,
            z=zeros,
            qw=qw,
            qx=qx,
            qy=qy,
            qz=qz,
            vx=per_frame(ego.vx),
            vy=per_frame(ego.vy),
            vz=zeros,
            acceleration_x=per_frame(ego.ax),
            acceleration_y=per_frame(ego.ay),
            acceleration_z=zeros,
            angular_rate_x=zeros,
            angular_rate_y=zeros,
            angular_rate_z=zeros,
            epsg=32611,
            log_token=log_token,
        )
        w.write_lidar_pcs(
            token=frames,
            next_token=[*frames[1:], None],
            prev_token=[None, *frames[:-1]],
            ego_pose_token=poses,
            lidar_token=lidar_token,
            scene_token=[scene_tokens[s] for s in scenes.of_frame],
            filename=[pc_filename.format(i) for i in range(n)],
            timestamp=ts,
        )
        w.write_tracks(
            token=track_tokens,
            category_token=[cats[c] for c in tracks.category],
            width=tracks.width,
            length=tracks.length,
            height=tracks.height,
        )
        w.write_lidar_boxes(
            token=derive_tokens(ns, "lidar_box", range(nb)),
            lidar_pc_token=frame_arr[np.asarray(boxes.frame, np.int64)],
            track_token=[track_tokens[k] for k in boxes.track],
            next_token=[None] * nb,
            prev_token=[None] * nb,
            x=boxes.x,
            y=boxes.y,
            z=np.zeros(nb) if boxes.z is None else boxes.z,
            width=boxes.width,
            length=boxes.length,
            height=boxes.height,
            vx=boxes.vx,
            vy=boxes.vy,
            vz=np.zeros(nb),
            yaw=boxes.yaw,
            confidence=np.ones(nb),
        )
        lights = lights or LightRows()
        n_tl = len(lights.frame)
        w.write_traffic_lights(
            token=derive_tokens(ns, "traffic_light_status", range(n_tl)),
            lidar_pc_token=[frames[f] for f in lights.frame],
            lane_connector_id=lights.lane_connector_id,
            status=lights.status,
        )
        w.write_scenario_tags(
            token=derive_tokens(ns, "scenario_tag", range(len(tags))),
            lidar_pc_token=[frames[f] for f, _, _ in tags],
            type=[t for _, t, _ in tags],
            agent_track_token=[None if k is None else track_tokens[k] for _, _, k in tags],
        )
    return LogTokens(log_token, scene_tokens, frames, poses, track_tokens, cats)
