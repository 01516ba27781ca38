"""Streaming writer of one nuPlan log database (SQLite), in the devkit's schema.

Usage::

    with LogWriter(path) as w:
        w.write_log(...); w.write_lidar(...); w.write_categories(...)
        for chunk in chunks:           # any write_* may be called many times
            w.write_ego_poses(...); w.write_lidar_pcs(...); w.write_lidar_boxes(...)

The file is built under a temporary name in the target's folder and renamed onto ``path`` only
when the ``with`` block ends without an exception; on error the temporary file is deleted.
Everything goes into one transaction with the journal off (a crash loses only the temporary
file), and the secondary indexes are built once at the end, which is faster than maintaining
them row by row.

Array arguments may be numpy arrays or Python sequences of equal length. Tokens are lowercase
hex strings; None writes NULL (NaN floats are stored as NULL too, which is how SQLite binds NaN).
"""

from __future__ import annotations

import pickle
import sqlite3
from pathlib import Path
from types import TracebackType
from typing import Any, Mapping, Optional, Sequence

import numpy as np

from cafe_ad.io import tmp_name
from cafe_ad.nuplan.schema import (
    CATEGORY_NAMES,
    MERGED_POINT_CLOUD,
    TABLES,
    TRAFFIC_LIGHT_STRINGS,
    create_statements,
    index_statements,
)
from cafe_ad.nuplan.tokens import to_blob

PICKLE_PROTOCOL = 4  # fixed, so the same inputs give the same bytes on every Python version
ROADBLOCK_SEPARATOR = " "  # the devkit reads scene.roadblock_ids with .split(" ")

# Bulk-load pragmas: the temporary file is worthless until renamed, so durability is not needed.
_BULK_PRAGMAS = ("PRAGMA journal_mode=OFF", "PRAGMA synchronous=OFF", "PRAGMA temp_store=MEMORY")


def yaw_to_quaternion(yaw: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Heading (rad, CCW about +z) -> unit quaternion (qw, qx, qy, qz), w first; vectorized."""
    half = 0.5 * np.asarray(yaw, dtype=np.float64)
    zero = np.zeros_like(half)
    return np.cos(half), zero, zero.copy(), np.sin(half)


def quaternion_to_yaw(qw: Any, qx: Any, qy: Any, qz: Any) -> np.ndarray:
    """Quaternion (w first) -> yaw in (-pi, pi], as ``pyquaternion.Quaternion(q).yaw_pitch_roll[0]``.

    pyquaternion normalises first (a zero quaternion stays zero) and uses
    ``atan2(2 (w z - x y), 1 - 2 (y^2 + z^2))`` (note the minus: it differs from the usual ZYX
    formula for non-planar rotations, and the devkit's headings follow pyquaternion).
    """
    q = np.stack(np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (qw, qx, qy, qz))))
    norm = np.sqrt(np.sum(q * q, axis=0))
    q = q / np.where(norm > 0.0, norm, 1.0)
    w, x, y, z = q
    return np.arctan2(2.0 * (w * z - x * y), 1.0 - 2.0 * (y * y + z * z))


def _tokens(values: Sequence[Optional[str]]) -> list[Optional[bytes]]:
    return [None if t is None else bytes.fromhex(t) for t in values]


def _floats(values: Any) -> list[Optional[float]]:
    # numpy turns None into NaN, which SQLite binds as NULL.
    return np.asarray(values, dtype=np.float64).tolist()


def _ints(values: Any) -> list[int]:
    return np.asarray(values, dtype=np.int64).tolist()


def _texts(values: Sequence[Optional[str]]) -> list[Optional[str]]:
    return [None if v is None else str(v) for v in values]


class LogWriter:
    """Streams one log DB: writes <path> under a temporary name, renames on successful close."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self._tmp = tmp_name(self.path)
        self._conn: Optional[sqlite3.Connection] = None

    # -- lifecycle -----------------------------------------------------------------------------
    def __enter__(self) -> "LogWriter":
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp.unlink(missing_ok=True)
        conn = sqlite3.connect(self._tmp, isolation_level=None)
        for pragma in _BULK_PRAGMAS:
            conn.execute(pragma)
        conn.execute("BEGIN")
        for ddl in create_statements():
            conn.execute(ddl)
        self._conn = conn
        return self

    def __exit__(
        self,
        exc_type: Optional[type[BaseException]],
        exc: Optional[BaseException],
        tb: Optional[TracebackType],
    ) -> None:
        conn, self._conn = self._conn, None
        if conn is None:
            return
        try:
            if exc_type is None:
                for ddl in index_statements():
                    conn.execute(ddl)
                conn.execute("COMMIT")
            conn.close()
        except BaseException:
            conn.close()
            self._tmp.unlink(missing_ok=True)
            raise
        if exc_type is None:
            self._tmp.replace(self.path)
        else:
            self._tmp.unlink(missing_ok=True)

    def _insert(self, table: str, columns: dict[str, list]) -> None:
        """Bulk insert; ``columns`` maps column name -> equal-length list of SQLite values."""
        if self._conn is None:
            raise RuntimeError(f"{self.path}: LogWriter used outside its 'with' block")
        lengths = {name: len(vals) for name, vals in columns.items()}
        if len(set(lengths.values())) > 1:
            raise ValueError(f"{self.path}: {table}: columns differ in length: {lengths}")
        known = {c.name for c in TABLES[table]}
        unknown = set(columns) - known
        if unknown:
            raise ValueError(f"{self.path}: {table}: unknown column(s) {sorted(unknown)}")
        names = list(columns)
        sql = f"INSERT INTO {table} ({', '.join(names)}) VALUES ({', '.join('?' * len(names))})"
        self._conn.executemany(sql, zip(*columns.values()))

    # -- one-row tables ----------------------------------------------------------------------
    def write_log(
        self, *, token: str, vehicle_name: str, date: str, timestamp: int, logfile: str, location: str, map_version: str
    ) -> None:
        """The log row; ``map_version`` is the map name (e.g. 'us-nv-las-vegas-strip')."""
        self._insert(
            "log",
            {
                "token": [to_blob(token)],
                "vehicle_name": [vehicle_name],
                "date": [date],
                "timestamp": [int(timestamp)],
                "logfile": [logfile],
                "location": [location],
                "map_version": [map_version],
            },
        )

    def write_lidar(
        self,
        *,
        token: str,
        log_token: str,
        channel: str = MERGED_POINT_CLOUD,
        model: str,
        translation: list[float],
        rotation: list[float],
    ) -> None:
        """A lidar sensor; translation [x, y, z] (m) and rotation [w, x, y, z] are pickled lists."""
        self._insert(
            "lidar",
            {
                "token": [to_blob(token)],
                "log_token": [to_blob(log_token)],
                "channel": [channel],
                "model": [model],
                "translation": [pickle.dumps([float(v) for v in translation], protocol=PICKLE_PROTOCOL)],
                "rotation": [pickle.dumps([float(v) for v in rotation], protocol=PICKLE_PROTOCOL)],
            },
        )

    def write_categories(
        self, tokens_by_name: Mapping[str, str], descriptions: Mapping[str, str] | None = None
    ) -> None:
        """Category rows; names must be nuPlan's (schema.CATEGORY_NAMES)."""
        unknown = sorted(set(tokens_by_name) - set(CATEGORY_NAMES))
        if unknown:
            raise ValueError(f"{self.path}: unknown category name(s) {unknown}; known: {CATEGORY_NAMES}")
        names = list(tokens_by_name)
        desc = descriptions or {}
        self._insert(
            "category",
            {
                "token": _tokens([tokens_by_name[n] for n in names]),
                "name": names,
                "description": [desc.get(n) for n in names],
            },
        )

    # -- streamed tables ---------------------------------------------------------------------
    def write_scenes(
        self,
        *,
        token: Sequence[str],
        log_token: str,
        name: Sequence[str],
        goal_ego_pose_token: Sequence[str | None],
        roadblock_ids: Sequence[Sequence[str]],
    ) -> None:
        """Scene rows; each scene's roadblock ids are joined with a space (ids may not contain one)."""
        joined = []
        for ids in roadblock_ids:
            ids = [str(i) for i in ids]
            if any(ROADBLOCK_SEPARATOR in i or not i for i in ids):
                raise ValueError(f"{self.path}: roadblock ids must be non-empty and space-free: {ids}")
            joined.append(ROADBLOCK_SEPARATOR.join(ids))
        self._insert(
            "scene",
            {
                "token": _tokens(token),
                "log_token": [to_blob(log_token)] * len(joined),
                "name": _texts(name),
                "goal_ego_pose_token": _tokens(goal_ego_pose_token),
                "roadblock_ids": joined,
            },
        )

    def write_ego_poses(
        self,
        *,
        token,
        timestamp,
        x,
        y,
        z,
        qw,
        qx,
        qy,
        qz,
        vx,
        vy,
        vz,
        acceleration_x,
        acceleration_y,
        acceleration_z,
        angular_rate_x,
        angular_rate_y,
        angular_rate_z,
        epsg: int,
        log_token: str,
    ) -> None:
        """Ego poses: timestamp µs, x/y/z global m (rear axle), quaternion w first, v/a/rates ego-local."""
        tok = _tokens(token)
        cols = {"token": tok, "timestamp": _ints(timestamp)}
        floats = dict(
            x=x,
            y=y,
            z=z,
            qw=qw,
            qx=qx,
            qy=qy,
            qz=qz,
            vx=vx,
            vy=vy,
            vz=vz,
            acceleration_x=acceleration_x,
            acceleration_y=acceleration_y,
            acceleration_z=acceleration_z,
            angular_rate_x=angular_rate_x,
            angular_rate_y=angular_rate_y,
            angular_rate_z=angular_rate_z,
        )
        cols.update({k: _floats(v) for k, v in floats.items()})
        cols["epsg"] = [int(epsg)] * len(tok)
        cols["log_token"] = [to_blob(log_token)] * len(tok)
        self._insert("ego_pose", cols)

    def write_lidar_pcs(
        self, *, token, next_token, prev_token, ego_pose_token, lidar_token: str, scene_token, filename, timestamp
    ) -> None:
        """Lidar point-cloud frames (timestamp µs); next/prev chain the frames, None at the ends."""
        tok = _tokens(token)
        self._insert(
            "lidar_pc",
            {
                "token": tok,
                "next_token": _tokens(next_token),
                "prev_token": _tokens(prev_token),
                "ego_pose_token": _tokens(ego_pose_token),
                "lidar_token": [to_blob(lidar_token)] * len(tok),
                "scene_token": _tokens(scene_token),
                "filename": _texts(filename),
                "timestamp": _ints(timestamp),
            },
        )

    def write_tracks(self, *, token, category_token, width, length, height) -> None:
        """Tracks (one per object); sizes in m."""
        self._insert(
            "track",
            {
                "token": _tokens(token),
                "category_token": _tokens(category_token),
                "width": _floats(width),
                "length": _floats(length),
                "height": _floats(height),
            },
        )

    def write_lidar_boxes(
        self,
        *,
        token,
        lidar_pc_token,
        track_token,
        next_token,
        prev_token,
        x,
        y,
        z,
        width,
        length,
        height,
        vx,
        vy,
        vz,
        yaw,
        confidence,
    ) -> None:
        """Object boxes per frame: centre global m, size m, velocity global m/s, yaw global rad."""
        cols = {
            "token": _tokens(token),
            "lidar_pc_token": _tokens(lidar_pc_token),
            "track_token": _tokens(track_token),
            "next_token": _tokens(next_token),
            "prev_token": _tokens(prev_token),
        }
        floats = dict(
            x=x,
            y=y,
            z=z,
            width=width,
            length=length,
            height=height,
            vx=vx,
            vy=vy,
            vz=vz,
            yaw=yaw,
            confidence=confidence,
        )
        cols.update({k: _floats(v) for k, v in floats.items()})
        self._insert("lidar_box", cols)

    def write_traffic_lights(self, *, token, lidar_pc_token, lane_connector_id, status: Sequence[str]) -> None:
        """Traffic-light status per frame; lane_connector_id = GPKG lane_connectors fid."""
        status = [str(s) for s in status]
        bad = sorted(set(status) - set(TRAFFIC_LIGHT_STRINGS))
        if bad:
            raise ValueError(f"{self.path}: unknown traffic light status {bad}; known: {list(TRAFFIC_LIGHT_STRINGS)}")
        self._insert(
            "traffic_light_status",
            {
                "token": _tokens(token),
                "lidar_pc_token": _tokens(lidar_pc_token),
                "lane_connector_id": _ints(lane_connector_id),
                "status": status,
            },
        )

    def write_scenario_tags(
        self, *, token, lidar_pc_token, type: Sequence[str], agent_track_token: Sequence[str | None]
    ) -> None:
        """Scenario tags; several per frame allowed; unknown type strings are kept as given."""
        self._insert(
            "scenario_tag",
            {
                "token": _tokens(token),
                "lidar_pc_token": _tokens(lidar_pc_token),
                "type": _texts(type),
                "agent_track_token": _tokens(agent_track_token),
            },
        )
