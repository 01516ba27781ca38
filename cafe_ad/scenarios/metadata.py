"""Per-log scenario metadata: one Arrow table of tagged scenarios with curation descriptors.

Rows: one per (token, scenario type) over the tagged frames of the log's **valid scenes** (the
devkit drops the first 2 and last 2 scenes by name). A frame with several tags gives several
rows, one per distinct type — what the devkit's builder returns when it is asked for one type at
a time. ``is_max_type`` marks the row the devkit's single-label listing (``MAX(type)``) keeps,
so ``WHERE is_max_type`` is the one-row-per-token view; ``num_types_at_token`` counts the rows
of the token. All descriptors are computed for every tagged frame of the log at once.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
import pandas as pd
import pyarrow as pa

from cafe_ad.nuplan.containers import EgoStates, TagRows
from cafe_ad.nuplan.errors import NuPlanFormatError
from cafe_ad.nuplan.log_reader import LogDB
from cafe_ad.nuplan.schema import TrafficLightStatusType
from cafe_ad.outputs import SCENARIO_TYPE
from cafe_ad.scenarios.config import DescriptorConfig
from cafe_ad.scenarios.descriptors import (
    arc_length,
    future_displacement,
    future_lateral,
    object_descriptors,
    route_descriptors,
)
from cafe_ad.scenarios.route_map import RouteMap, traversal_connectors

SCENARIO_SCHEMA = pa.schema(
    [
        ("token", pa.string()),  # lidar_pc token, 16 hex
        ("log_name", pa.string()),  # db file name without .db
        ("location", pa.string()),  # log.location
        ("map_name", pa.string()),  # log.map_version
        ("scene_token", pa.string()),
        ("timestamp_us", pa.int64()),  # lidar_pc timestamp
        (SCENARIO_TYPE, pa.string()),
        ("is_max_type", pa.bool_()),  # the devkit's MAX(type) label of the token
        ("num_types_at_token", pa.int16()),
        ("ego_speed_mps", pa.float64()),  # |(vx, vy)| at the rear axle
        ("ego_accel_lon_mps2", pa.float64()),  # ego-local x acceleration
        ("ego_accel_lat_mps2", pa.float64()),  # ego-local y acceleration
        ("num_vehicles", pa.int32()),  # within descriptors.radius_m
        ("num_pedestrians", pa.int32()),
        ("num_cyclists", pa.int32()),
        ("num_static", pa.int32()),  # cones, barriers, czone signs, generic objects
        ("has_lead", pa.bool_()),
        ("lead_gap_m", pa.float64()),  # bumper to bumper, NULL without lead
        ("lead_speed_mps", pa.float64()),
        ("light_status", pa.string()),  # green/yellow/red/unknown of the next route connector
        ("light_connector_id", pa.int64()),  # its lane_connectors fid, -1 none
        ("intersection_distance_m", pa.float64()),  # NULL when none within the horizon
        ("future_displacement_m", pa.float64()),  # over descriptors.future_horizon_s
        ("future_lateral_m", pa.float64()),  # ego-frame lateral offset (+ left) at the horizon
        ("expert_moves", pa.bool_()),
    ]
)

LOG_SCHEMA = pa.schema(
    [
        ("log_name", pa.string()),
        ("file", pa.string()),
        ("location", pa.string()),
        ("map_name", pa.string()),
        ("vehicle_name", pa.string()),
        ("duration_s", pa.float64()),
        ("num_scenes", pa.int32()),
        ("num_tags", pa.int64()),
        ("num_tokens", pa.int64()),
        ("num_scenarios", pa.int64()),
        ("scenarios_digest", pa.string()),  # scenario_digest of the log's rows: the same tags, the same digest
        ("map_available", pa.bool_()),
        ("error", pa.string()),
    ]
)


def map_loads(logs: pd.DataFrame) -> np.ndarray:
    """(n,) bool: the log-table rows (LOG_SCHEMA) whose location's map loaded; a log unread (null)
    counts as without, since none of its scenarios can be simulated."""
    return logs["map_available"].fillna(False).astype(bool).to_numpy()


DIGEST_HEX = 16  # 64 bits: collisions between distinct scenario sets are not a concern at any log count
_STATUS_NAMES = np.array([s.name.lower() for s in sorted(TrafficLightStatusType)], dtype=object)


@dataclass(frozen=True)
class LogMetadata:
    """What one log contributes: its scenario rows (SCENARIO_SCHEMA) and its log row (LOG_SCHEMA)."""

    scenarios: pa.Table
    log: dict


def log_name_of(path: Path) -> str:
    return Path(path).name.removesuffix(".db")


def scenario_digest(tokens: np.ndarray, types: np.ndarray) -> str:
    """16 hex digits of SHA-256 over the sorted (token, type) rows: the identity of a set of
    tagged scenarios, independent of row and log order, so two roots (or two runs of the
    generator) can be compared log by log without their files."""
    lines = sorted(f"{tok}\t{typ}\n" for tok, typ in zip(tokens.tolist(), types.tolist()))
    return hashlib.sha256("".join(lines).encode()).hexdigest()[:DIGEST_HEX]


def failed_log(path: Path, reason: str) -> LogMetadata:
    """The log row of an unreadable log (no scenarios)."""
    row = {f.name: None for f in LOG_SCHEMA}
    row.update(log_name=log_name_of(path), file=str(path), error=reason)
    return LogMetadata(SCENARIO_SCHEMA.empty_table(), row)


def _scenario_rows(db: LogDB, tags: TagRows) -> pd.DataFrame:
    """(token, type) rows of tagged frames in valid scenes, with the MAX(type) flag."""
    types = sorted({str(t) for t in tags.type if t is not None})
    if not types:
        return pd.DataFrame({"token": [], "timestamp_us": [], SCENARIO_TYPE: [], "max_type": []})
    listed = db.scenarios(types=types)  # valid scenes only, one MAX(type) per token
    pairs = pd.DataFrame({"token": tags.lidar_pc_token, SCENARIO_TYPE: tags.type}).drop_duplicates()
    valid = pd.DataFrame({"token": listed.token, "timestamp_us": listed.timestamp_us, "max_type": listed.scenario_type})
    return (
        valid.merge(pairs, on="token", how="inner")
        .sort_values(["timestamp_us", SCENARIO_TYPE], kind="stable")
        .reset_index(drop=True)
    )


def _frame_index(ego: EgoStates, tokens: np.ndarray, path: Path) -> np.ndarray:
    idx = pd.Index(ego.token).get_indexer(tokens)
    if np.any(idx < 0):
        raise NuPlanFormatError(path, f"{int((idx < 0).sum())} tagged lidar_pc rows have no MergedPointCloud ego pose")
    return idx


def extract_log(path: Path, cfg: DescriptorConfig, route_map: Optional[RouteMap]) -> LogMetadata:
    """Read one log and compute its scenario rows; raises NuPlanFormatError on a bad file."""
    path = Path(path)
    with LogDB(path) as db:
        info = db.log
        scenes = db.scenes()
        tags = db.all_tags()
        rows = _scenario_rows(db, tags)
        ego = db.ego_poses_all()
        tokens, inverse = (
            np.unique(rows["token"].to_numpy(dtype=object), return_inverse=True)
            if len(rows)
            else (np.zeros(0, object), np.zeros(0, np.int64))
        )
        frame = _frame_index(ego, tokens, path)
        objects = db.tracked_objects_for(list(tokens))
        lights = db.traffic_lights_for(list(tokens))

    obj = object_descriptors(
        ego.x[frame],
        ego.y[frame],
        ego.heading[frame],
        objects.frame,
        objects.category,
        objects.x,
        objects.y,
        objects.length,
        objects.vx,
        objects.vy,
        cfg,
    )
    xy = np.stack([ego.x, ego.y], axis=1)
    if route_map is not None:
        inside = route_map.in_intersection(xy)
        pose_connector = traversal_connectors(inside, xy, route_map)
    else:
        inside = np.zeros(len(ego), bool)
        pose_connector = np.full(len(ego), -1, np.int64)
    route = route_descriptors(
        arc_length(ego.x, ego.y),
        inside,
        pose_connector,
        frame,
        lights.frame,
        lights.lane_connector_id,
        lights.status,
        cfg,
        int(TrafficLightStatusType.UNKNOWN),
    )
    disp = future_displacement(ego.timestamp_us, ego.x, ego.y, frame, cfg.future_horizon_s)
    lateral = future_lateral(ego.timestamp_us, ego.x, ego.y, ego.heading, frame, cfg.future_horizon_s)
    per_frame = {
        "scene_token": ego.scene_token[frame],
        "ego_speed_mps": np.hypot(ego.vx[frame], ego.vy[frame]),
        "ego_accel_lon_mps2": ego.ax[frame],
        "ego_accel_lat_mps2": ego.ay[frame],
        "num_vehicles": obj.num_vehicles,
        "num_pedestrians": obj.num_pedestrians,
        "num_cyclists": obj.num_cyclists,
        "num_static": obj.num_static,
        "has_lead": obj.has_lead,
        "lead_gap_m": obj.lead_gap_m,
        "lead_speed_mps": obj.lead_speed_mps,
        "light_status": _STATUS_NAMES[route.light_status.astype(np.int64)],
        "light_connector_id": route.light_connector_id,
        "intersection_distance_m": route.intersection_distance_m,
        "future_displacement_m": disp,
        "future_lateral_m": lateral,
        "expert_moves": disp > cfg.moving_threshold_m,
    }
    n_at_token = np.bincount(inverse, minlength=len(tokens)).astype(np.int16)
    columns = {
        "token": rows["token"].to_numpy(dtype=object),
        "log_name": np.full(len(rows), log_name_of(path), object),
        "location": np.full(len(rows), info.location, object),
        "map_name": np.full(len(rows), info.map_version, object),
        "timestamp_us": rows["timestamp_us"].to_numpy(np.int64),
        SCENARIO_TYPE: rows[SCENARIO_TYPE].to_numpy(dtype=object),
        "is_max_type": (rows[SCENARIO_TYPE] == rows["max_type"]).to_numpy(),
        "num_types_at_token": n_at_token[inverse],
    }
    columns.update({k: np.asarray(v)[inverse] for k, v in per_frame.items()})
    # from_pandas: NaN ("none", e.g. no lead) is stored as NULL, so SQL aggregates skip it
    table = pa.table(
        {f.name: pa.array(columns[f.name], type=f.type, from_pandas=True) for f in SCENARIO_SCHEMA},
        schema=SCENARIO_SCHEMA,
    )
    duration = float(ego.timestamp_us[-1] - ego.timestamp_us[0]) / 1e6 if len(ego) else 0.0
    log_row = {
        "log_name": log_name_of(path),
        "file": str(path),
        "location": info.location,
        "map_name": info.map_version,
        "vehicle_name": info.vehicle_name,
        "duration_s": duration,
        "num_scenes": len(scenes),
        "num_tags": len(tags.type),
        "num_tokens": len(tokens),
        "num_scenarios": len(rows),
        "scenarios_digest": scenario_digest(columns["token"], columns[SCENARIO_TYPE]),
        "map_available": route_map is not None,
        "error": None,
    }
    return LogMetadata(table, log_row)
