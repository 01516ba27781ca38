"""Read-only access to one nuPlan log database, with nuplan-devkit 1.2.2's query semantics.

Per-token methods mirror ``nuplan/database/nuplan_db/nuplan_scenario_queries.py`` (same joins,
filters and ordering, so they give the devkit's answers, see tests/nuplan/test_log_devkit_fixture.py).
Bulk methods (``ego_poses_all``, ``tracked_objects_for``, ``traffic_lights_for``, ``scenes``,
``all_tags``) read a whole log or a window in one query each, for the metadata extractor and
the feature builder.

Opening validates cheaply: the SQLite header (magic, declared size against the file size, which
catches truncation) and ``pragma table_info`` of every required table. Any later SQLite error
(a corrupt page) is raised as ``NuPlanFormatError`` naming the file and what was being read.
An unknown lidar_pc token is a caller error and raises ``KeyError``.
"""

from __future__ import annotations

import sqlite3
from functools import cached_property
from pathlib import Path
from types import TracebackType
from typing import Any, Optional, Sequence

import numpy as np
import pandas as pd

from cafe_ad.nuplan.containers import (
    EgoStates,
    LogInfo,
    ScenarioRows,
    SceneInfo,
    TagRows,
    TrackedObjects,
    TrafficLights,
)
from cafe_ad.nuplan.errors import NuPlanFormatError
from cafe_ad.nuplan.log_writer import ROADBLOCK_SEPARATOR, quaternion_to_yaw
from cafe_ad.nuplan.schema import (
    AGENT_TYPES,
    CATEGORY_TYPES,
    MERGED_POINT_CLOUD,
    REQUIRED_TABLES,
    TABLES,
    TRAFFIC_LIGHT_STRINGS,
)
from cafe_ad.nuplan.tokens import to_blob
from cafe_ad.outputs import SCENARIO_TYPE

_EGO_COLS = "ep.x, ep.y, ep.qw, ep.qx, ep.qy, ep.qz, ep.vx, ep.vy, ep.acceleration_x, ep.acceleration_y"
_MERGED_LIDARS = f"SELECT token FROM lidar WHERE channel = '{MERGED_POINT_CLOUD}'"
_UNKNOWN_CATEGORY = -1
_MISSING_FRAME = -1  # timestamp of a requested token that is not a lidar_pc
_NO_TRACK = -2  # category of a box whose track (or its category row) is missing
# Read-only logs are memory-mapped: pages come straight from the OS cache instead of being
# copied into SQLite's own (~25% faster bulk reads); the size is an upper bound, not a reservation.
_MMAP_BYTES = 1 << 34
_CATEGORY_CASE = (
    "CASE c.name "
    + " ".join(f"WHEN '{n}' THEN {int(t)}" for n, t in CATEGORY_TYPES.items())
    + f" ELSE {_UNKNOWN_CATEGORY} END"
)
_STATUS_CASE = (  # the devkit's CASE: green/yellow/red, anything else UNKNOWN
    "CASE "
    + " ".join(f"WHEN tl.status = '{s}' THEN {int(v)}" for s, v in TRAFFIC_LIGHT_STRINGS.items() if s != "unknown")
    + f" ELSE {int(TRAFFIC_LIGHT_STRINGS['unknown'])} END"
)


# SQLite file header (https://www.sqlite.org/fileformat.html#the_database_header).
_SQLITE_MAGIC = b"SQLite format 3\x00"
_HEADER_BYTES = 100
_PAGE_SIZE_65536 = 1  # a stored page size of 1 means 65536


def check_sqlite_header(path: Path) -> None:
    """Raise NuPlanFormatError unless ``path`` starts with an SQLite header whose declared
    size fits the file (a cheap truncation check that reads 100 bytes)."""
    size = path.stat().st_size
    with path.open("rb") as fh:
        head = fh.read(_HEADER_BYTES)
    if len(head) < len(_SQLITE_MAGIC) or head[: len(_SQLITE_MAGIC)] != _SQLITE_MAGIC:
        raise NuPlanFormatError(path, "not an SQLite database (bad header)")
    if len(head) < _HEADER_BYTES:
        raise NuPlanFormatError(path, f"truncated SQLite database: {size} bytes, shorter than its header")
    page_size = int.from_bytes(head[16:18], "big")
    page_size = 65536 if page_size == _PAGE_SIZE_65536 else page_size
    change_counter, n_pages, valid_for = (int.from_bytes(head[i : i + 4], "big") for i in (24, 28, 92))
    # The in-header page count is trustworthy only when version-valid-for equals the change counter.
    if n_pages and valid_for == change_counter and size < n_pages * page_size:
        raise NuPlanFormatError(
            path, f"truncated SQLite database: header declares {n_pages * page_size} bytes, the file has {size}"
        )


def _hex(col: str) -> str:
    """SQL for a token column as lowercase hex, NULL kept (hex(NULL) would give '')."""
    return f"CASE WHEN {col} IS NULL THEN NULL ELSE lower(hex({col})) END"


def _hex_tokens(blobs: np.ndarray) -> np.ndarray:
    """Blob tokens -> 16-character lowercase hex strings (None kept)."""
    return _obj([None if b is None else bytes(b).hex() for b in blobs])


def _obj(values: Sequence[Any]) -> np.ndarray:
    out = np.empty(len(values), dtype=object)
    out[:] = values
    return out


# Column kinds of a fetch spec: tokens/strings as objects, floats (NULL -> NaN), integers.
_OBJ, _F64, _I64, _I8 = "O", "f8", "i8", "i1"


def _to_arrays(rows: list[tuple], spec: Sequence[tuple[str, str]]) -> dict[str, np.ndarray]:
    """Fetched rows -> one contiguous array per named column (structured-array conversion in C,
    several times faster than transposing in Python). Raises TypeError on NULL in an int column."""
    table = np.fromiter(rows, dtype=np.dtype(list(spec)), count=len(rows))
    return {name: np.ascontiguousarray(table[name]) for name, _ in spec}


_SCENARIO_SPEC = (("token", _OBJ), ("timestamp_us", _I64), ("map_name", _OBJ), (SCENARIO_TYPE, _OBJ))
_EGO_SPEC = (
    ("token", _OBJ),
    ("timestamp_us", _I64),
    *((k, _F64) for k in ("x", "y", "qw", "qx", "qy", "qz", "vx", "vy", "ax", "ay")),
)
_BOX_SPEC = (
    ("frame", _I64),
    ("token", _OBJ),
    ("track_token", _OBJ),
    *((k, _F64) for k in ("x", "y", "z", "yaw", "width", "length", "height", "vx", "vy")),
)


def _split_roadblocks(text: Optional[str]) -> list[str]:
    return text.split(ROADBLOCK_SEPARATOR) if text else []


class LogDB:
    """One log database, opened read-only (``mode=ro``) and validated on open."""

    def __init__(self, path: Path):
        self.path = Path(path)
        if not self.path.exists():
            raise NuPlanFormatError(self.path, "log database not found")
        if not self.path.is_file():
            raise NuPlanFormatError(self.path, "not a regular file")
        check_sqlite_header(self.path)
        try:
            self._conn = sqlite3.connect(f"{self.path.resolve().as_uri()}?mode=ro", uri=True)
        except sqlite3.Error as err:
            raise NuPlanFormatError(self.path, f"cannot open as SQLite: {err}") from None
        try:
            self._conn.execute(f"PRAGMA mmap_size = {_MMAP_BYTES}")
            self._validate()
        except BaseException:
            self._conn.close()
            raise

    # -- lifecycle / validation --------------------------------------------------------------
    def __enter__(self) -> "LogDB":
        return self

    def __exit__(
        self, exc_type: Optional[type[BaseException]], exc: Optional[BaseException], tb: Optional[TracebackType]
    ) -> None:
        self.close()

    def close(self) -> None:
        self._conn.close()

    def _rows(self, sql: str, params: Sequence[Any] = (), what: str = "the log") -> list[tuple]:
        try:
            return self._conn.execute(sql, params).fetchall()
        except sqlite3.DatabaseError as err:
            raise NuPlanFormatError(self.path, f"corrupt or unreadable database while reading {what}: {err}") from None

    def _fetch(
        self, sql: str, spec: Sequence[tuple[str, str]], params: Sequence[Any] = (), what: str = "the log"
    ) -> dict[str, np.ndarray]:
        rows = self._rows(sql, params, what)
        try:
            return _to_arrays(rows, spec)
        except (TypeError, ValueError) as err:
            raise NuPlanFormatError(self.path, f"bad value (NULL or wrong type) in {what}: {err}") from None

    def _validate(self) -> None:
        for table in REQUIRED_TABLES:
            have = {row[1] for row in self._rows(f"PRAGMA table_info({table})", what=f"table {table}")}
            if not have:
                raise NuPlanFormatError(self.path, f"missing table '{table}'")
            missing = [c.name for c in TABLES[table] if c.name not in have]
            if missing:
                raise NuPlanFormatError(self.path, f"table '{table}' is missing column(s) {', '.join(missing)}")

    def _temp_tokens(self, name: str, tokens: Sequence[str]) -> None:
        """Load tokens into TEMP table ``name(idx, token)``; idx = position in ``tokens``."""
        self._rows(f"CREATE TEMP TABLE IF NOT EXISTS {name} (idx INTEGER PRIMARY KEY, token BLOB)")
        self._rows(f"CREATE INDEX IF NOT EXISTS temp.{name}_token ON {name} (token)")
        self._rows(f"DELETE FROM {name}")
        try:
            self._conn.executemany(
                f"INSERT INTO {name} VALUES (?, ?)", zip(range(len(tokens)), (to_blob(t) for t in tokens))
            )
        except sqlite3.DatabaseError as err:
            raise NuPlanFormatError(self.path, f"cannot build a temporary token table: {err}") from None

    def _lidar_pc_timestamp(self, token: str) -> int:
        rows = self._rows("SELECT timestamp FROM lidar_pc WHERE token = ?", (to_blob(token),), "lidar_pc")
        if not rows:
            raise KeyError(f"{self.path}: no lidar_pc with token {token}")
        return int(rows[0][0])

    # -- log ---------------------------------------------------------------------------------
    @cached_property
    def log(self) -> LogInfo:
        rows = self._rows(
            "SELECT lower(hex(token)), vehicle_name, date, timestamp, logfile, location, map_version FROM log",
            what="table log",
        )
        if len(rows) != 1:
            raise NuPlanFormatError(self.path, f"table 'log' should hold one row, has {len(rows)}")
        return LogInfo(*rows[0])

    @property
    def map_name(self) -> str:
        return self.log.map_version

    # -- scenario listing (devkit queries) ---------------------------------------------------
    def tags(self) -> list[tuple[str, str]]:
        """(type, lidar_pc token) of every tag: get_lidarpc_tokens_with_scenario_tag_from_db."""
        sql = (
            "SELECT st.type, lower(hex(lp.token)) FROM lidar_pc AS lp "
            "LEFT OUTER JOIN scenario_tag AS st ON lp.token = st.lidar_pc_token "
            "WHERE st.type IS NOT NULL ORDER BY st.type ASC NULLS LAST"
        )
        return [tuple(r) for r in self._rows(sql, what="scenario tags")]

    def scenarios(
        self,
        types: Optional[Sequence[str]] = None,
        tokens: Optional[Sequence[str]] = None,
        map_names: Optional[Sequence[str]] = None,
        remove_invalid_goals: bool = False,
    ) -> ScenarioRows:
        """get_scenarios_from_db: frames of valid scenes, one MAX(type) each, ordered by timestamp.

        Without ``types`` every frame of a valid scene is listed (untagged ones with type None);
        with ``types`` only frames carrying one of them. ``remove_invalid_goals`` drops scenes
        without a goal ego pose.
        """
        joins, where, params = [], [], []
        if remove_invalid_goals:
            joins.append(
                "INNER JOIN scene AS s2 ON s2.token = lp.scene_token "
                "INNER JOIN ego_pose AS g ON s2.goal_ego_pose_token = g.token"
            )
        if tokens is not None:
            self._temp_tokens("cafe_filter_tokens", tokens)
            joins.append("INNER JOIN (SELECT DISTINCT token FROM cafe_filter_tokens) AS ft ON ft.token = lp.token")
        if types is not None:
            where.append(f"st.type IN ({', '.join('?' * len(types))})")
            params += list(types)
        if map_names is not None:
            where.append(f"l.map_version IN ({', '.join('?' * len(map_names))})")
            params += list(map_names)
        sql = f"""
            WITH ordered_scenes AS (SELECT token, ROW_NUMBER() OVER (ORDER BY name ASC) AS row_num FROM scene),
                 num_scenes AS (SELECT COUNT(*) AS cnt FROM scene),
                 valid_scenes AS (SELECT o.token FROM ordered_scenes AS o CROSS JOIN num_scenes AS n
                                  -- the devkit drops the first 2 and the last 2 scenes by name
                                  WHERE o.row_num >= 3 AND o.row_num < n.cnt - 1)
            SELECT lower(hex(lp.token)), lp.timestamp, l.map_version, MAX(st.type)
            FROM lidar_pc AS lp
            LEFT OUTER JOIN scenario_tag AS st ON lp.token = st.lidar_pc_token
            INNER JOIN lidar AS ld ON ld.token = lp.lidar_token
            INNER JOIN log AS l ON ld.log_token = l.token
            INNER JOIN valid_scenes AS vs ON lp.scene_token = vs.token
            {" ".join(joins)}
            {("WHERE " + " AND ".join(where)) if where else ""}
            GROUP BY lp.token, lp.timestamp, l.map_version
            ORDER BY lp.timestamp ASC"""
        c = self._fetch(sql, _SCENARIO_SPEC, params, "the scenario listing")
        return ScenarioRows(c["token"], c["timestamp_us"], c["map_name"], c[SCENARIO_TYPE])

    # -- ego ---------------------------------------------------------------------------------
    def _ego_states(self, sql: str, params: Sequence[Any], with_scene: bool = False) -> EgoStates:
        """Rows of (lidar_pc token, timestamp, _EGO_COLS[, scene token]) -> EgoStates."""
        spec = _EGO_SPEC + ((("scene_token", _OBJ),) if with_scene else ())
        c = self._fetch(sql, spec, params, "ego poses")
        heading = quaternion_to_yaw(c["qw"], c["qx"], c["qy"], c["qz"])
        return EgoStates(
            c["token"],
            c["timestamp_us"],
            c["x"],
            c["y"],
            heading,
            c["vx"],
            c["vy"],
            c["ax"],
            c["ay"],
            c.get("scene_token"),
        )

    def ego_state(self, token: str) -> EgoStates:
        """Ego state at one lidar_pc (length 1): get_ego_state_for_lidarpc_token_from_db."""
        sql = (
            f"SELECT lower(hex(lp.token)), lp.timestamp, {_EGO_COLS} FROM ego_pose AS ep "
            "INNER JOIN lidar_pc AS lp ON lp.ego_pose_token = ep.token WHERE lp.token = ?"
        )
        ego = self._ego_states(sql, (to_blob(token),))
        if not len(ego):
            raise KeyError(f"{self.path}: no lidar_pc with token {token}")
        return ego

    def sampled_ego_states(self, token: str, sample_indexes: Sequence[int], future: bool) -> EgoStates:
        """get_sampled_ego_states_from_db: MergedPointCloud frames at row offsets ``sample_indexes``
        from ``token`` (0 = the frame itself), forward if ``future`` else backward; ascending time."""
        cmp, order = (">=", "ASC") if future else ("<=", "DESC")
        idx = [int(i) for i in sample_indexes]
        sql = f"""
            WITH ordered AS (
                SELECT lp.token, lp.ego_pose_token, lp.timestamp,
                       ROW_NUMBER() OVER (ORDER BY lp.timestamp {order}) AS row_num
                FROM lidar_pc AS lp
                WHERE lp.timestamp {cmp} (SELECT timestamp FROM lidar_pc WHERE token = ?)
                  AND lp.lidar_token IN ({_MERGED_LIDARS}))
            SELECT lower(hex(o.token)), o.timestamp, {_EGO_COLS}
            FROM ego_pose AS ep INNER JOIN ordered AS o ON o.ego_pose_token = ep.token
            WHERE (o.row_num - 1) IN ({", ".join("?" * len(idx))})
            ORDER BY o.timestamp ASC"""
        self._lidar_pc_timestamp(token)
        return self._ego_states(sql, [to_blob(token), *idx])

    def ego_poses_all(self) -> EgoStates:
        """Ego state at every MergedPointCloud lidar_pc of the log, by timestamp, with scene tokens."""
        sql = (
            f"SELECT lower(hex(lp.token)), lp.timestamp, {_EGO_COLS}, {_hex('lp.scene_token')} "
            "FROM lidar_pc AS lp INNER JOIN ego_pose AS ep ON lp.ego_pose_token = ep.token "
            f"WHERE lp.lidar_token IN ({_MERGED_LIDARS}) ORDER BY lp.timestamp ASC"
        )
        return self._ego_states(sql, (), with_scene=True)

    # -- objects and lights ------------------------------------------------------------------
    def tracked_objects(self, token: str) -> TrackedObjects:
        """Boxes at one frame: get_tracked_objects_for_lidarpc_token_from_db."""
        return self.tracked_objects_for([token])

    def _load_frames(self, tokens: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
        """Fill TEMP table cafe_frames with ``tokens``; return per-request (token, timestamp_us).

        Per-row frame columns are then broadcast with numpy instead of being fetched per box
        (fetching is per-cell Python work). A token not in lidar_pc gets timestamp -1 and no rows.
        """
        self._temp_tokens("cafe_frames", tokens)
        c = self._fetch(
            "SELECT f.idx, lp.timestamp FROM cafe_frames AS f INNER JOIN lidar_pc AS lp ON lp.token = f.token",
            (("idx", _I64), ("ts", _I64)),
            what="lidar_pc",
        )
        timestamps = np.full(len(tokens), _MISSING_FRAME, dtype=np.int64)
        timestamps[c["idx"]] = c["ts"]
        return _obj([str(t).lower() for t in tokens]), timestamps

    def _track_categories(self) -> dict[bytes, int]:
        """track token (blob) -> schema.TrackedObjectType value, for every track of the log.

        One small query per log instead of two B-tree lookups per box (the join doubled the
        cost of reading boxes); an unknown category name is an error, as in the devkit."""
        rows = self._rows(
            f"SELECT t.token, {_CATEGORY_CASE}, c.name FROM track AS t "
            "INNER JOIN category AS c ON c.token = t.category_token",
            what="track",
        )
        bad = sorted({name for _, code, name in rows if code == _UNKNOWN_CATEGORY})
        if bad:
            raise NuPlanFormatError(self.path, f"unknown category name(s) {bad}")
        return {bytes(token): code for token, code, _ in rows}

    def tracked_objects_for(self, tokens: Sequence[str]) -> TrackedObjects:
        """Boxes at many frames in one query, grouped by ``frame`` (index into ``tokens``).

        Tokens come back as blobs and are hex-encoded here (cheaper than SQL's hex per row);
        a box whose track has no category row is dropped, as the devkit's inner join does."""
        frame_tokens, frame_ts = self._load_frames(tokens)
        sql = """
            SELECT f.idx, lb.token, lb.track_token,
                   lb.x, lb.y, lb.z, lb.yaw, lb.width, lb.length, lb.height, lb.vx, lb.vy
            FROM cafe_frames AS f
            INNER JOIN lidar_pc AS lp ON lp.token = f.token
            INNER JOIN lidar_box AS lb ON lb.lidar_pc_token = f.token
            ORDER BY f.idx, lb.rowid"""
        c = self._fetch(sql, _BOX_SPEC, what="tracked objects")
        # factorize: hash the per-box track blobs once in C, then map and hex only the tracks
        track_code, tracks = pd.factorize(c["track_token"], use_na_sentinel=True)
        track_category = self._track_categories()
        per_track = np.array([track_category.get(bytes(t), _NO_TRACK) for t in tracks] + [_NO_TRACK], np.int16)
        category = per_track[track_code]  # sentinel -1 (NULL track) picks the trailing _NO_TRACK
        track_hex = _hex_tokens(np.append(tracks.astype(object), None))[track_code]
        keep = category != _NO_TRACK
        if not keep.all():
            c = {k: v[keep] for k, v in c.items()}
            category, track_hex = category[keep], track_hex[keep]
        category = category.astype(np.int8)
        frame = c["frame"]
        is_agent = np.isin(category, [int(t) for t in AGENT_TYPES])
        return TrackedObjects(
            frame,
            frame_tokens[frame],
            frame_ts[frame],
            _hex_tokens(c["token"]),
            track_hex,
            category,
            c["x"],
            c["y"],
            c["z"],
            c["yaw"],
            c["width"],
            c["length"],
            c["height"],
            np.where(is_agent, c["vx"], 0.0),
            np.where(is_agent, c["vy"], 0.0),
        )

    def traffic_lights(self, token: str) -> TrafficLights:
        """Lights at one frame: get_traffic_light_status_for_lidarpc_token_from_db."""
        return self.traffic_lights_for([token])

    def traffic_lights_for(self, tokens: Sequence[str]) -> TrafficLights:
        """Lights at many frames in one query, grouped by ``frame`` (index into ``tokens``)."""
        frame_tokens, frame_ts = self._load_frames(tokens)
        sql = f"""
            SELECT f.idx, tl.lane_connector_id, {_STATUS_CASE}
            FROM cafe_frames AS f
            INNER JOIN lidar_pc AS lp ON lp.token = f.token
            INNER JOIN traffic_light_status AS tl ON tl.lidar_pc_token = f.token
            ORDER BY f.idx, tl.rowid"""
        c = self._fetch(sql, (("frame", _I64), ("lane", _I64), ("status", _I8)), what="traffic lights")
        frame = c["frame"]
        return TrafficLights(frame, frame_tokens[frame], frame_ts[frame], c["lane"], c["status"])

    # -- scenes, routes, goals, windows ------------------------------------------------------
    def roadblock_ids(self, token: str) -> list[str]:
        """Route roadblock ids of the frame's scene (space-separated in the DB)."""
        sql = (
            "SELECT s.roadblock_ids FROM scene AS s INNER JOIN lidar_pc AS lp ON lp.scene_token = s.token "
            "WHERE lp.token = ?"
        )
        rows = self._rows(sql, (to_blob(token),), "scene roadblock ids")
        if not rows:
            raise KeyError(f"{self.path}: no lidar_pc with a scene for token {token}")
        return _split_roadblocks(rows[0][0])

    def mission_goal(self, token: str) -> Optional[tuple[float, float, float]]:
        """(x, y, heading) of the frame's scene goal ego pose, or None when it has none."""
        sql = (
            "SELECT ep.x, ep.y, ep.qw, ep.qx, ep.qy, ep.qz FROM ego_pose AS ep "
            "INNER JOIN scene AS s ON s.goal_ego_pose_token = ep.token "
            "INNER JOIN lidar_pc AS lp ON lp.scene_token = s.token WHERE lp.token = ?"
        )
        rows = self._rows(sql, (to_blob(token),), "mission goal")
        if not rows:
            return None
        x, y, *q = rows[0]
        return float(x), float(y), float(quaternion_to_yaw(*q))

    def scenes(self) -> list[SceneInfo]:
        """Every scene, ordered by name, with its goal pose (or None) and roadblock ids."""
        sql = (
            "SELECT lower(hex(s.token)), s.name, g.x, g.y, g.qw, g.qx, g.qy, g.qz, s.roadblock_ids "
            "FROM scene AS s LEFT JOIN ego_pose AS g ON g.token = s.goal_ego_pose_token ORDER BY s.name ASC"
        )
        out = []
        for tok, name, x, y, qw, qx, qy, qz, roads in self._rows(sql, what="scenes"):
            goal = None if x is None else (float(x), float(y), float(quaternion_to_yaw(qw, qx, qy, qz)))
            out.append(SceneInfo(tok, name, goal, _split_roadblocks(roads)))
        return out

    def all_tags(self) -> TagRows:
        """Every scenario_tag row, ordered by its frame's timestamp, then type."""
        sql = (
            f"SELECT lower(hex(st.lidar_pc_token)), st.type, {_hex('st.agent_track_token')} "
            "FROM scenario_tag AS st LEFT JOIN lidar_pc AS lp ON lp.token = st.lidar_pc_token "
            "ORDER BY lp.timestamp ASC, st.type ASC, st.rowid ASC"
        )
        c = self._fetch(sql, (("token", _OBJ), ("type", _OBJ), ("agent", _OBJ)), what="scenario tags")
        return TagRows(c["token"], c["type"], c["agent"])

    def window_tokens(self, token: str, duration_s: float, offset_s: float, subsample_ratio: float) -> list[str]:
        """MergedPointCloud frames of a scenario window (get_sampled_sensor_tokens_in_time_window_from_db):
        start = t + offset, end = start + duration (µs, truncated as the devkit's int()),
        every int(1/ratio)-th frame with start <= timestamp <= end."""
        start = int(self._lidar_pc_timestamp(token) + offset_s * 1e6)
        end = int(start + duration_s * 1e6)
        step = int(1.0 / subsample_ratio)
        sql = f"""
            WITH ordered AS (
                SELECT lp.token, ROW_NUMBER() OVER (ORDER BY lp.timestamp ASC) AS row_num
                FROM lidar_pc AS lp
                WHERE lp.lidar_token IN ({_MERGED_LIDARS}) AND lp.timestamp >= ? AND lp.timestamp <= ?)
            SELECT lower(hex(token)) FROM ordered WHERE (row_num - 1) % ? = 0 ORDER BY row_num ASC"""
        return [r[0] for r in self._rows(sql, (start, end, step), "window tokens")]
