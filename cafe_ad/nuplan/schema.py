"""The nuPlan log database schema: tables, columns, DDL, indexes and the enums stored in it.

Source: nuplan-devkit 1.2.2. Table and column names, SQL types, NOT NULL flags and primary keys
follow the CREATE TABLEs of ``nuplan/database/nuplan_db/test/minimal_db_test_utils.py`` (the
devkit's own DB generator, the one that wrote ``shared/fixtures/devkit-minimal.db``); foreign
keys follow the ORM (``nuplan/database/nuplan_db_orm/*.py``). One deliberate choice where the
two disagree: ``camera.width/height`` are INTEGER as in the ORM (the test DDL says FLOAT).

``TABLES`` is the machine-readable form; ``create_statements()`` renders it as DDL, so the two
cannot drift. The reader validates a file against ``TABLES`` (``REQUIRED_TABLES`` only: camera
and image are written, empty, for completeness but never read).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import Optional

BLOB = "BLOB"
TEXT = "TEXT"
INTEGER = "INTEGER"
FLOAT = "FLOAT"
VARCHAR64 = "VARCHAR(64)"
VARCHAR128 = "VARCHAR(128)"
VARCHAR8 = "VARCHAR(8)"

MERGED_POINT_CLOUD = "MergedPointCloud"  # the lidar channel every devkit query selects


@dataclass(frozen=True)
class LogColumn:
    """One column of a log-DB table.

    Attributes:
        name: column name, exactly as the devkit spells it.
        sql_type: declared SQL type ('BLOB', 'VARCHAR(64)', 'INTEGER', 'FLOAT', 'TEXT').
        nullable: False renders NOT NULL.
        pk: part of the table's PRIMARY KEY.
        fk: referenced '<table>.<column>' or None.
    """

    name: str
    sql_type: str
    nullable: bool = True
    pk: bool = False
    fk: Optional[str] = None


def _token() -> LogColumn:
    return LogColumn("token", BLOB, nullable=False, pk=True)


def _ref(name: str, table: str, nullable: bool = True) -> LogColumn:
    return LogColumn(name, BLOB, nullable=nullable, fk=f"{table}.token")


def _floats(*names: str) -> tuple[LogColumn, ...]:
    return tuple(LogColumn(n, FLOAT) for n in names)


TABLES: dict[str, tuple[LogColumn, ...]] = {
    "log": (
        _token(),
        LogColumn("vehicle_name", VARCHAR64),
        LogColumn("date", VARCHAR64),
        LogColumn("timestamp", INTEGER),
        LogColumn("logfile", VARCHAR64),
        LogColumn("location", VARCHAR64),
        LogColumn("map_version", VARCHAR64),
    ),
    "scene": (
        _token(),
        _ref("log_token", "log", nullable=False),
        LogColumn("name", TEXT),
        _ref("goal_ego_pose_token", "ego_pose"),
        LogColumn("roadblock_ids", TEXT),
    ),
    "lidar": (
        _token(),
        _ref("log_token", "log", nullable=False),
        LogColumn("channel", VARCHAR64),
        LogColumn("model", VARCHAR64),
        LogColumn("translation", BLOB),
        LogColumn("rotation", BLOB),
    ),
    "lidar_pc": (
        _token(),
        _ref("next_token", "lidar_pc"),
        _ref("prev_token", "lidar_pc"),
        _ref("ego_pose_token", "ego_pose", nullable=False),
        _ref("lidar_token", "lidar", nullable=False),
        _ref("scene_token", "scene"),
        LogColumn("filename", VARCHAR128),
        LogColumn("timestamp", INTEGER),
    ),
    "ego_pose": (
        _token(),
        LogColumn("timestamp", INTEGER),
        *_floats("x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz"),
        *_floats("acceleration_x", "acceleration_y", "acceleration_z"),
        *_floats("angular_rate_x", "angular_rate_y", "angular_rate_z"),
        LogColumn("epsg", INTEGER),
        _ref("log_token", "log", nullable=False),
    ),
    "lidar_box": (
        _token(),
        _ref("lidar_pc_token", "lidar_pc", nullable=False),
        _ref("track_token", "track", nullable=False),
        _ref("next_token", "lidar_box"),
        _ref("prev_token", "lidar_box"),
        *_floats("x", "y", "z", "width", "length", "height", "vx", "vy", "vz", "yaw", "confidence"),
    ),
    "track": (
        _token(),
        _ref("category_token", "category", nullable=False),
        *_floats("width", "length", "height"),
    ),
    "category": (
        _token(),
        LogColumn("name", VARCHAR64),
        LogColumn("description", TEXT),
    ),
    "scenario_tag": (
        _token(),
        _ref("lidar_pc_token", "lidar_pc", nullable=False),
        LogColumn("type", TEXT),
        _ref("agent_track_token", "track"),
    ),
    "traffic_light_status": (
        _token(),
        _ref("lidar_pc_token", "lidar_pc", nullable=False),
        LogColumn("lane_connector_id", INTEGER),
        LogColumn("status", VARCHAR8),
    ),
    "camera": (
        _token(),
        _ref("log_token", "log", nullable=False),
        LogColumn("channel", VARCHAR64),
        LogColumn("model", VARCHAR64),
        LogColumn("translation", BLOB),
        LogColumn("rotation", BLOB),
        LogColumn("intrinsic", BLOB),
        LogColumn("distortion", BLOB),
        LogColumn("width", INTEGER),
        LogColumn("height", INTEGER),
    ),
    "image": (
        _token(),
        _ref("next_token", "image"),
        _ref("prev_token", "image"),
        _ref("ego_pose_token", "ego_pose", nullable=False),
        _ref("camera_token", "camera", nullable=False),
        LogColumn("filename_jpg", VARCHAR128),
        LogColumn("timestamp", INTEGER),
    ),
}

# Tables the reader queries; a log without one of them is malformed. camera/image are optional
# (many nuPlan splits ship without camera data and the scenario queries only join them on demand).
REQUIRED_TABLES: tuple[str, ...] = (
    "log",
    "scene",
    "lidar",
    "lidar_pc",
    "ego_pose",
    "lidar_box",
    "track",
    "category",
    "scenario_tag",
    "traffic_light_status",
)

# Secondary indexes for the devkit's and our bulk queries. The 'cafe_' prefix keeps the names
# apart from anything a devkit-written DB may already hold.
INDEXES: dict[str, tuple[str, tuple[str, ...]]] = {
    "cafe_idx_lidar_pc_timestamp": ("lidar_pc", ("timestamp",)),
    "cafe_idx_lidar_pc_scene_token": ("lidar_pc", ("scene_token",)),
    "cafe_idx_lidar_box_lidar_pc_token": ("lidar_box", ("lidar_pc_token",)),
    "cafe_idx_lidar_box_track_token": ("lidar_box", ("track_token",)),
    "cafe_idx_scenario_tag_lidar_pc_token": ("scenario_tag", ("lidar_pc_token",)),
    "cafe_idx_traffic_light_status_lidar_pc_token": ("traffic_light_status", ("lidar_pc_token",)),
}


def create_table_sql(table: str) -> str:
    """CREATE TABLE for one table of ``TABLES`` (NOT NULL, PRIMARY KEY, FOREIGN KEY clauses)."""
    cols = TABLES[table]
    lines = [f"{c.name} {c.sql_type}{'' if c.nullable else ' NOT NULL'}" for c in cols]
    pks = [c.name for c in cols if c.pk]
    if pks:
        lines.append(f"PRIMARY KEY ({', '.join(pks)})")
    for c in cols:
        if c.fk:
            ref_table, ref_col = c.fk.split(".")
            lines.append(f"FOREIGN KEY({c.name}) REFERENCES {ref_table} ({ref_col})")
    body = ",\n\t".join(lines)
    return f"CREATE TABLE {table} (\n\t{body}\n)"


def create_statements() -> list[str]:
    """DDL for every table, in ``TABLES`` order."""
    return [create_table_sql(t) for t in TABLES]


def index_statements() -> list[str]:
    """CREATE INDEX IF NOT EXISTS for every entry of ``INDEXES``."""
    return [
        f"CREATE INDEX IF NOT EXISTS {name} ON {table} ({', '.join(cols)})" for name, (table, cols) in INDEXES.items()
    ]


class TrackedObjectType(IntEnum):
    """nuplan.common.actor_state.tracked_objects_types.TrackedObjectType: same order and values."""

    VEHICLE = 0
    PEDESTRIAN = 1
    BICYCLE = 2
    TRAFFIC_CONE = 3
    BARRIER = 4
    CZONE_SIGN = 5
    GENERIC_OBJECT = 6
    EGO = 7


# category.name -> type: the devkit's raw_mapping['global2local'] + local2agent_type.
CATEGORY_TYPES: dict[str, TrackedObjectType] = {
    "vehicle": TrackedObjectType.VEHICLE,
    "bicycle": TrackedObjectType.BICYCLE,
    "pedestrian": TrackedObjectType.PEDESTRIAN,
    "traffic_cone": TrackedObjectType.TRAFFIC_CONE,
    "barrier": TrackedObjectType.BARRIER,
    "czone_sign": TrackedObjectType.CZONE_SIGN,
    "generic_object": TrackedObjectType.GENERIC_OBJECT,
}
CATEGORY_NAMES: tuple[str, ...] = tuple(CATEGORY_TYPES)

# Agents keep their velocity; static objects are built as StaticObject, which has none (the
# devkit reports zero velocity for them).
AGENT_TYPES: frozenset[TrackedObjectType] = frozenset(
    {TrackedObjectType.VEHICLE, TrackedObjectType.PEDESTRIAN, TrackedObjectType.BICYCLE}
)


class TrafficLightStatusType(IntEnum):
    """nuplan.common.maps.maps_datatypes.TrafficLightStatusType values."""

    GREEN = 0
    YELLOW = 1
    RED = 2
    UNKNOWN = 3


# traffic_light_status.status strings; anything else reads as UNKNOWN (the devkit's CASE ... ELSE 3).
TRAFFIC_LIGHT_STRINGS: dict[str, TrafficLightStatusType] = {
    "green": TrafficLightStatusType.GREEN,
    "yellow": TrafficLightStatusType.YELLOW,
    "red": TrafficLightStatusType.RED,
    "unknown": TrafficLightStatusType.UNKNOWN,
}
