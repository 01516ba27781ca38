"""A small reusable nuPlan log builder for the tests (random values, on tests/support/nuplan_log).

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

from cafe_ad.nuplan.schema import CATEGORY_NAMES
from cafe_ad.nuplan.tokens import derive_tokens
from tests.support.nuplan_log import FRAME_US, BoxRows, EgoRows, LightRows, SceneRows, TrackRows, write_synthetic_log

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
    scene_tokens = derive_tokens(ns, "scene", range(n_scenes))
    frame_tokens = np.array(derive_tokens(ns, "lidar_pc", range(n_frames)), dtype=object)
    frame_scene = np.repeat(np.arange(n_scenes), frames_per_scene)
    timestamps = start_us + FRAME_US * np.arange(n_frames, dtype=np.int64)
    heading = rng.uniform(-np.pi, np.pi, n_frames)
    ego = {k: rng.normal(0, 50, n_frames) for k in ("x", "y", "vx", "vy", "ax", "ay")}
    ego["heading"] = heading
    goal_frame = [int(i * frames_per_scene + frames_per_scene - 1) if i % 3 else None for i in range(n_scenes)]
    roadblocks = [[str(100 + i), str(200 + i)] if i % 2 == 0 else [str(300 + i)] for i in range(n_scenes)]
    track_tokens = derive_tokens(ns, "track", range(n_agents))
    track_category = [CATEGORY_NAMES[i % len(CATEGORY_NAMES)] for i in range(n_agents)]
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
    tag_list = [
        (f, t, track_tokens[0] if (n_agents and k % 2 == 0) else None)
        for f, types in (tags or {}).items()
        for k, t in enumerate(types)
    ]

    write_synthetic_log(
        path,
        start_us=start_us,
        ego_pose_lag_us=EGO_POSE_LAG_US,
        map_version=MAP_NAME,
        vehicle_name="test-vehicle",
        category_descriptions={n: f"{n}." for n in CATEGORY_NAMES},
        pc_filename="pc_{}.pcd",
        ego=EgoRows(ego["x"], ego["y"], heading, ego["vx"], ego["vy"], ego["ax"], ego["ay"]),
        scenes=SceneRows(list(scene_names), frame_scene, goal_frame, roadblocks),
        tracks=TrackRows(track_category, np.ones(n_agents), np.ones(n_agents), np.ones(n_agents)),
        boxes=BoxRows(
            box["frame"],
            box["track"],
            box["x"],
            box["y"],
            box["yaw"],
            box["vx"],
            box["vy"],
            box["width"],
            box["length"],
            box["height"],
            box["z"],
        ),
        lights=LightRows(light["frame"], light["lane_connector_id"], light["status"]),
        tags=[(f, t, None if a is None else 0) for f, t, a in tag_list],
    )
    return BuiltLog(
        path,
        log_token,
        scene_tokens,
        list(scene_names),
        roadblocks,
        goal_frame,
        frame_tokens,
        frame_scene,
        timestamps,
        ego,
        box,
        track_tokens,
        track_category,
        light,
        tag_list,
    )


@pytest.fixture
def log_builder(tmp_path: Path) -> Callable[..., BuiltLog]:
    """Factory fixture: ``log_builder(name="x", **make_log_kwargs) -> BuiltLog`` under tmp_path."""

    def build(name: str = "test-log", **kwargs) -> BuiltLog:
        return make_log(tmp_path / f"{name}.db", **kwargs)

    return build
