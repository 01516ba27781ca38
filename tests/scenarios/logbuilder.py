"""Small nuPlan log databases with controlled ego motion and objects, written with LogWriter.

``write_log`` drives the ego along +x at ``speed`` (m/s, per frame) from (0, 0), heading 0, in
``n_scenes`` scenes; ``objects`` are boxes placed relative to the ego rear axle of a frame;
``tags`` maps frame -> types. ``write_params`` writes a params
file pointing at a data root, built from the repository's params.yaml.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import yaml

from cafe_ad.nuplan.log_writer import LogWriter, yaw_to_quaternion
from cafe_ad.nuplan.schema import CATEGORY_NAMES
from cafe_ad.nuplan.tokens import derive_tokens

REPO = Path(__file__).resolve().parents[2]
FRAME_US = 50_000
DB_GLOB = "nuplan-v1.1/splits/mini/*.db"


@dataclass(frozen=True)
class Box:
    """An object at ``frame``: category name, centre relative to the ego rear axle (m), length (m)."""

    frame: int
    category: str
    dx: float
    dy: float
    length: float = 4.0
    speed: float = 0.0


@dataclass
class Log:
    path: Path
    frame_tokens: list[str]
    x: np.ndarray


def write_log(path: Path, *, n_frames: int = 120, n_scenes: int = 6, speed: float | np.ndarray = 5.0,
              tags: Mapping[int, Sequence[str]] = {}, objects: Sequence[Box] = (),
              map_version: str = "us-nv-las-vegas-strip", start_us: int = 1_600_000_000_000_000) -> Log:
    ns = path.stem
    v = np.broadcast_to(np.asarray(speed, np.float64), (n_frames,)).copy()
    x = np.concatenate([[0.0], np.cumsum(v[:-1] * FRAME_US / 1e6)])
    y = np.zeros(n_frames)
    log_token, lidar_token = derive_tokens(ns, "log", [0])[0], derive_tokens(ns, "lidar", [0])[0]
    scene_tokens = derive_tokens(ns, "scene", range(n_scenes))
    frames = derive_tokens(ns, "lidar_pc", range(n_frames))
    poses = derive_tokens(ns, "ego_pose", range(n_frames))
    scene_of = np.minimum(np.arange(n_frames) * n_scenes // n_frames, n_scenes - 1)
    ts = start_us + FRAME_US * np.arange(n_frames, dtype=np.int64)
    cats = dict(zip(CATEGORY_NAMES, derive_tokens(ns, "category", range(len(CATEGORY_NAMES)))))
    qw, qx, qy, qz = yaw_to_quaternion(np.zeros(n_frames))
    z = np.zeros(n_frames)
    tag_list = [(f, t) for f, ts_ in tags.items() for t in ts_]
    nb = len(objects)
    tracks = derive_tokens(ns, "track", range(nb))
    with LogWriter(path) as w:
        w.write_log(token=log_token, vehicle_name="veh-01", date="2021-09-01", timestamp=int(start_us),
                    logfile=ns, location="las_vegas", map_version=map_version)
        w.write_lidar(token=lidar_token, log_token=log_token, model="test", translation=[0, 0, 1.5],
                      rotation=[1, 0, 0, 0])
        w.write_categories(cats)
        w.write_scenes(token=scene_tokens, log_token=log_token, name=[f"scene-{i:03d}" for i in range(n_scenes)],
                       goal_ego_pose_token=[None] * n_scenes, roadblock_ids=[["1"]] * n_scenes)
        w.write_ego_poses(token=poses, timestamp=ts, x=x, y=y, z=z, qw=qw, qx=qx, qy=qy, qz=qz, vx=v, vy=z, vz=z,
                          acceleration_x=z, acceleration_y=z, acceleration_z=z, angular_rate_x=z,
                          angular_rate_y=z, angular_rate_z=z, epsg=32611, log_token=log_token)
        w.write_lidar_pcs(token=frames, next_token=[*frames[1:], None], prev_token=[None, *frames[:-1]],
                          ego_pose_token=poses, lidar_token=lidar_token,
                          scene_token=[scene_tokens[s] for s in scene_of],
                          filename=[f"{i}.pcd" for i in range(n_frames)], timestamp=ts)
        w.write_tracks(token=tracks, category_token=[cats[b.category] for b in objects],
                       width=np.full(nb, 2.0), length=[b.length for b in objects], height=np.ones(nb))
        w.write_lidar_boxes(token=derive_tokens(ns, "lidar_box", range(nb)),
                            lidar_pc_token=[frames[b.frame] for b in objects], track_token=tracks,
                            next_token=[None] * nb, prev_token=[None] * nb,
                            x=[x[b.frame] + b.dx for b in objects], y=[b.dy for b in objects], z=np.zeros(nb),
                            width=np.full(nb, 2.0), length=[b.length for b in objects], height=np.ones(nb),
                            vx=[b.speed for b in objects], vy=np.zeros(nb), vz=np.zeros(nb), yaw=np.zeros(nb),
                            confidence=np.ones(nb))
        w.write_traffic_lights(token=[], lidar_pc_token=[], lane_connector_id=[], status=[])
        w.write_scenario_tags(token=derive_tokens(ns, "scenario_tag", range(len(tag_list))),
                              lidar_pc_token=[frames[f] for f, _ in tag_list], type=[t for _, t in tag_list],
                              agent_track_token=[None] * len(tag_list))
    return Log(path, frames, x)


def write_params(path: Path, root: Path, **sections: dict) -> Path:
    """A params file: the repository's, with data pointing at ``root`` and section overrides."""
    doc = yaml.safe_load((REPO / "params.yaml").read_text())
    doc["data"].update(nuplan_root=None, synthetic_root=str(root), db_glob=DB_GLOB)
    for name, values in sections.items():
        for k, val in values.items():
            if isinstance(val, dict):
                doc[name][k].update(val)
            else:
                doc[name][k] = val
    path.write_text(yaml.safe_dump(doc))
    return path
