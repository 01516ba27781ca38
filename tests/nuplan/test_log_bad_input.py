"""Malformed log databases raise NuPlanFormatError naming the file and the problem."""

from __future__ import annotations

import os
import shutil
import sqlite3
from pathlib import Path

import pytest

from cafe_ad.nuplan.errors import NuPlanFormatError
from cafe_ad.nuplan.log_reader import LogDB


@pytest.fixture
def good_log(log_builder):
    return log_builder(name="good", frames_per_scene=40, n_agents=4, tags={100: ["stationary"]}).path


def _expect(path: Path, *problem: str) -> NuPlanFormatError:
    with pytest.raises(NuPlanFormatError) as info:
        with LogDB(path) as db:  # some corruption only shows on the first full read
            db.scenarios()
            db.tracked_objects_for(list(db.ego_poses_all().token))
    message = str(info.value)
    assert path.name in message
    for word in problem:
        assert word in message, message
    return info.value


def _edit(path: Path, *sql: str) -> None:
    conn = sqlite3.connect(path)
    for statement in sql:
        conn.execute(statement)
    conn.commit()
    conn.close()


def test_good_log_opens(good_log: Path) -> None:
    with LogDB(good_log) as db:
        assert len(db.scenarios()) == 80  # 6 scenes, the middle 2 valid, 40 frames each


def test_missing_file(tmp_path: Path) -> None:
    _expect(tmp_path / "absent.db", "not found")


def test_directory(tmp_path: Path) -> None:
    (tmp_path / "folder.db").mkdir()
    _expect(tmp_path / "folder.db", "not a regular file")


@pytest.mark.parametrize(
    "content", [b"", b"hello, this is not a database\n" * 10, os.urandom(4096)], ids=["empty", "text", "random"]
)
def test_not_sqlite(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "junk.db"
    path.write_bytes(content)
    _expect(path, "not an SQLite database")


@pytest.mark.parametrize("table", ["lidar_pc", "scenario_tag", "traffic_light_status", "log"])
def test_missing_table(good_log: Path, table: str) -> None:
    _edit(good_log, f"DROP TABLE {table}")
    _expect(good_log, "missing table", table)


@pytest.mark.parametrize(
    "table, column", [("lidar_pc", "filename"), ("ego_pose", "qw"), ("scene", "roadblock_ids"), ("lidar_box", "yaw")]
)
def test_missing_column(good_log: Path, table: str, column: str) -> None:
    _edit(good_log, f"ALTER TABLE {table} DROP COLUMN {column}")
    _expect(good_log, table, column, "missing column")


@pytest.mark.parametrize("fraction", [0.02, 0.5, 0.9])
def test_truncated(good_log: Path, tmp_path: Path, fraction: float) -> None:
    cut = tmp_path / "cut.db"
    shutil.copy(good_log, cut)
    size = cut.stat().st_size
    with cut.open("r+b") as fh:
        fh.truncate(int(size * fraction))
    _expect(cut, "truncated")


def test_corrupt_pages(good_log: Path) -> None:
    """Garbage over the pages after the schema page (the header still looks right)."""
    size = good_log.stat().st_size
    with good_log.open("r+b") as fh:
        fh.seek(4096)
        fh.write(os.urandom(size - 4096))
    _expect(good_log, "corrupt")


def test_empty_log_table(good_log: Path) -> None:
    _edit(good_log, "DELETE FROM log")
    with LogDB(good_log) as db:
        with pytest.raises(NuPlanFormatError, match="one row"):
            _ = db.log


def test_unknown_category(good_log: Path) -> None:
    _edit(good_log, "UPDATE category SET name = 'spaceship' WHERE name = 'vehicle'")
    with LogDB(good_log) as db:
        with pytest.raises(NuPlanFormatError, match="spaceship"):
            db.tracked_objects_for(list(db.ego_poses_all().token))
