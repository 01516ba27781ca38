"""A small reusable nuPlan log builder for the tests (written with the project's LogWriter).

``make_log(path, ...)`` writes a log of ``len(scene_names)`` scenes of ``frames_per_scene``
frames at 20 Hz, ``n_agents`` boxes per frame (category cycling through nuPlan's names),
``n_lights`` traffic lights per frame and the given tags, and returns a ``BuiltLog`` holding
every value it wrote, so tests can compare the reader's answers against the inputs.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Optional, Sequence

import numpy as np
import pytest

from cafe_ad.nuplan.log_writer import LogWriter, yaw_to_quaternion
from cafe_ad.nuplan.schema import CATEGORY_NAMES
from cafe_ad.nuplan.tokens import derive_tokens

FRAME_US = 50_000  # 20 Hz lidar_pc
EGO_POSE_LAG_US = 333  # ego_pose.timestamp differs from lidar_pc.timestamp, as in real logs
MAP_NAME = "us-nv-las-vegas-strip"
LIGHT_STATUS = ("green", "yellow", "red", "unknown")


@dataclass
class BuiltLog:
    """What ``make_log`` wrote; arrays are per frame (F) or per box (F * n_agents)."""

    path: Path
    log_token: str
    scene_tokens: list[str]
    scene_names: list[str]
    roadblock_ids: list[list[str]]
    goal_frame: list[Optional[int]]
    frame_tokens: np.ndarray
    frame_scene: np.ndarray
    timestamps: np.ndarray
    ego: dict[str, np.ndarray]
    box: dict[str, np.ndarray]
    track_tokens: list[str]
    track_category: list[str]
    light: dict[str, np.ndarray]
    tags: list[tuple[int, str, Optional[str]]]


def make_log(
    path: Path,
    *,
    scene_names: Sequence[str] = ("scene-000", "scene-001", "scene-002", "scene-003", "scene-004", "scene-005"),
    frames_per_scene: int = 20,
    n_agents: int = 3,
    n_lights: int = 2,
    tags: Optional[Mapping[int, Sequence[str]]] = None,
    start_us: int = 1_600_000_000_000_000,
    seed: int = 0,
) -> BuiltLog:
    """Write a test log at ``path``; ``tags`` maps a frame index to its tag types."""
    rng = np.random.default_rng(seed)
    ns = path.stem
    n_scenes, n_frames = len(scene_names), len(scene_names) * frames_per_scene
    log_token = derive_tokens(ns, "log", [0])[0]
    lidar_token = derive_tokens(ns, "lidar", [0])[0]
    scene_tokens = derive_tokens(ns, "scene", range(n_scenes))
    frame_tokens = np.array(derive_tokens(ns, "lidar_pc", range(n_frames)), dtype=object)
    pose_tokens = derive_tokens(ns, "ego_pose", range(n_frames))
    frame_scene = np.repeat(np.arange(n_scenes), frames_per_scene)
    timestamps = start_us + FRAME_US * np.arange(n_frames, dtype=np.int64)
    heading = rng.uniform(-np.pi, np.pi, n_frames)
    ego = {k: rng.normal(0, 50, n_frames) for k in ("x", "y", "vx", "vy", "ax", "ay")}
    ego["heading"] = heading
    goal_frame = [int(i * frames_per_scene + frames_per_scene - 1) if i % 3 else None for i in range(n_scenes)]
    roadblocks = [[str(100 + i), str(200 + i)] if i % 2 == 0 else [str(300 + i)] for i in range(n_scenes)]
    track_tokens = derive_tokens(ns, "track", range(n_agents))
    track_category = [CATEGORY_NAMES[i % len(CATEGORY_NAMES)] for i in range(n_agents)]
    cat_tokens = dict(zip(CATEGORY_NAMES, derive_tokens(ns, "category", range(len(CATEGORY_NAMES)))))
    n_box = n_frames * n_agents
    box = {k: rng.normal(0, 100, n_box) for k in ("x", "y", "z", "yaw", "width", "length", "height", "vx", "vy")}
    box["token"] = np.array(derive_tokens(ns, "lidar_box", range(n_box)), dtype=object)
    box["frame"] = np.repeat(np.arange(n_frames), n_agents)
    box["track"] = np.tile(np.arange(n_agents), n_frames)
    n_tl = n_frames * n_lights
    light = {
        "frame": np.repeat(np.arange(n_frames), n_lights),
        "lane_connector_id": rng.integers(0, 10_000, n_tl),
        "status": rng.choice(LIGHT_STATUS, n_tl),
    }
    tag_list = [(f, t, track_tokens[0] if (n_agents and k % 2 == 0) else None)
                for f, types in (tags or {}).items() for k, t in enumerate(types)]

    qw, qx, qy, qz = yaw_to_quaternion(heading)
    zeros = np.zeros(n_frames)
    nxt = [*frame_tokens[1:], None]
    prv = [None, *frame_tokens[:-1]]
    with LogWriter(path) as w:
        w.write_log(token=log_token, vehicle_name="test-vehicle", date="2021-09-01", timestamp=start_us,
                    logfile=ns, location="las_vegas", map_version=MAP_NAME)
        w.write_lidar(token=lidar_token, log_token=log_token, model="test", translation=[0.0, 0.0, 1.5],
                      rotation=[1.0, 0.0, 0.0, 0.0])
        w.write_categories(cat_tokens, {n: f"{n}." for n in cat_tokens})
        w.write_scenes(token=scene_tokens, log_token=log_token, name=list(scene_names),
                       goal_ego_pose_token=[None if g is None else pose_tokens[g] for g in goal_frame],
                       roadblock_ids=roadblocks)
        w.write_ego_poses(token=pose_tokens, timestamp=timestamps + EGO_POSE_LAG_US, x=ego["x"], y=ego["y"],
                          z=zeros, qw=qw, qx=qx, qy=qy, qz=qz, vx=ego["vx"], vy=ego["vy"], vz=zeros,
                          acceleration_x=ego["ax"], acceleration_y=ego["ay"], acceleration_z=zeros,
                          angular_rate_x=zeros, angular_rate_y=zeros, angular_rate_z=zeros,
                          epsg=32611, log_token=log_token)
        w.write_lidar_pcs(token=frame_tokens, next_token=nxt, prev_token=prv, ego_pose_token=pose_tokens,
                          lidar_token=lidar_token, scene_token=[scene_tokens[s] for s in frame_scene],
                          filename=[f"pc_{i}.pcd" for i in range(n_frames)], timestamp=timestamps)
        w.write_tracks(token=track_tokens, category_token=[cat_tokens[c] for c in track_category],
                       width=np.ones(n_agents), length=np.ones(n_agents), height=np.ones(n_agents))
        w.write_lidar_boxes(token=box["token"], lidar_pc_token=frame_tokens[box["frame"]],
                            track_token=[track_tokens[t] for t in box["track"]], next_token=[None] * n_box,
                            prev_token=[None] * n_box, x=box["x"], y=box["y"], z=box["z"], width=box["width"],
                            length=box["length"], height=box["height"], vx=box["vx"], vy=box["vy"],
                            vz=np.zeros(n_box), yaw=box["yaw"], confidence=np.ones(n_box))
        w.write_traffic_lights(token=derive_tokens(ns, "traffic_light_status", range(n_tl)),
                               lidar_pc_token=frame_tokens[light["frame"]],
                               lane_connector_id=light["lane_connector_id"], status=light["status"])
        w.write_scenario_tags(token=derive_tokens(ns, "scenario_tag", range(len(tag_list))),
                              lidar_pc_token=[frame_tokens[f] for f, _, _ in tag_list],
                              type=[t for _, t, _ in tag_list], agent_track_token=[a for _, _, a in tag_list])
    return BuiltLog(path, log_token, scene_tokens, list(scene_names), roadblocks, goal_frame, frame_tokens,
                    frame_scene, timestamps, ego, box, track_tokens, track_category, light, tag_list)


@pytest.fixture
def log_builder(tmp_path: Path) -> Callable[..., BuiltLog]:
    """Factory fixture: ``log_builder(name="x", **make_log_kwargs) -> BuiltLog`` under tmp_path."""

    def build(name: str = "test-log", **kwargs) -> BuiltLog:
        return make_log(tmp_path / f"{name}.db", **kwargs)

    return build
