"""A written log DB has exactly the schema of ``TABLES``; enums and quaternion helpers."""

from __future__ import annotations

import math
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cafe_ad.nuplan.log_writer import LogWriter, quaternion_to_yaw, yaw_to_quaternion
from cafe_ad.nuplan.schema import (
    CATEGORY_NAMES,
    CATEGORY_TYPES,
    INDEXES,
    REQUIRED_TABLES,
    TABLES,
    TrackedObjectType,
    TrafficLightStatusType,
)

DEVKIT_FIXTURE = Path(__file__).resolve().parents[3] / "shared" / "fixtures" / "devkit-minimal.db"


@pytest.fixture
def empty_db(tmp_path: Path) -> sqlite3.Connection:
    path = tmp_path / "empty.db"
    with LogWriter(path):
        pass
    conn = sqlite3.connect(path)
    yield conn
    conn.close()


def test_table_info_matches_tables(empty_db: sqlite3.Connection) -> None:
    names = {r[0] for r in empty_db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    assert names == set(TABLES)
    for table, cols in TABLES.items():
        # pragma table_info rows: (cid, name, type, notnull, dflt_value, pk)
        got = [(r[1], r[2], bool(r[3]), r[5] > 0) for r in empty_db.execute(f"PRAGMA table_info({table})")]
        assert got == [(c.name, c.sql_type, not c.nullable, c.pk) for c in cols], table


def test_foreign_keys_match_tables(empty_db: sqlite3.Connection) -> None:
    for table, cols in TABLES.items():
        # pragma foreign_key_list rows: (id, seq, table, from, to, ...)
        got = {(r[3], f"{r[2]}.{r[4]}") for r in empty_db.execute(f"PRAGMA foreign_key_list({table})")}
        assert got == {(c.name, c.fk) for c in cols if c.fk}, table


def test_indexes_exist(empty_db: sqlite3.Connection) -> None:
    rows = empty_db.execute("SELECT name, tbl_name FROM sqlite_master WHERE type = 'index' AND name LIKE 'cafe_%'")
    assert {name: tbl for name, tbl in rows} == {name: tbl for name, (tbl, _) in INDEXES.items()}


@pytest.mark.skipif(not DEVKIT_FIXTURE.exists(), reason="no devkit fixture beside the checkout")
def test_columns_agree_with_devkit_ddl() -> None:
    """Same column names, order, NOT NULL and PK as the devkit's own generator (types may differ
    only where the ORM and the test DDL disagree: camera.width/height)."""
    conn = sqlite3.connect(f"{DEVKIT_FIXTURE.as_uri()}?mode=ro", uri=True)
    try:
        for table, cols in TABLES.items():
            got = [(r[1], bool(r[3]), r[5] > 0) for r in conn.execute(f"PRAGMA table_info({table})")]
            assert got == [(c.name, not c.nullable, c.pk) for c in cols], table
            types = {r[1]: r[2] for r in conn.execute(f"PRAGMA table_info({table})")}
            differ = {c.name for c in cols if types[c.name] != c.sql_type}
            assert differ <= ({"width", "height"} if table == "camera" else set()), (table, differ)
    finally:
        conn.close()


def test_required_tables_are_known() -> None:
    assert set(REQUIRED_TABLES) <= set(TABLES)


def test_enums_match_devkit() -> None:
    assert [t.name for t in sorted(TrackedObjectType)] == [
        "VEHICLE",
        "PEDESTRIAN",
        "BICYCLE",
        "TRAFFIC_CONE",
        "BARRIER",
        "CZONE_SIGN",
        "GENERIC_OBJECT",
        "EGO",
    ]
    assert [int(t) for t in sorted(TrackedObjectType)] == list(range(8))
    assert {n: CATEGORY_TYPES[n].name.lower() for n in CATEGORY_NAMES} == {n: n for n in CATEGORY_NAMES}
    assert [(s.name, int(s)) for s in TrafficLightStatusType] == [
        ("GREEN", 0),
        ("YELLOW", 1),
        ("RED", 2),
        ("UNKNOWN", 3),
    ]


angles = st.floats(-50.0, 50.0, allow_nan=False)


@given(st.lists(angles, min_size=1, max_size=20))
def test_yaw_quaternion_round_trip(yaws: list[float]) -> None:
    yaw = np.array(yaws)
    qw, qx, qy, qz = yaw_to_quaternion(yaw)
    np.testing.assert_allclose(qw**2 + qx**2 + qy**2 + qz**2, 1.0, atol=1e-12)
    back = quaternion_to_yaw(qw, qx, qy, qz)
    # Same angle modulo 2*pi.
    np.testing.assert_allclose(np.cos(back - yaw), 1.0, atol=1e-9)
    assert np.all((back > -math.pi - 1e-12) & (back <= math.pi + 1e-12))


@given(angles, st.floats(1e-3, 1e3))
def test_yaw_is_scale_invariant(yaw: float, scale: float) -> None:
    """pyquaternion normalises before taking yaw, so an unnormalised quaternion gives the same yaw."""
    q = np.array(yaw_to_quaternion(yaw), dtype=float)
    assert quaternion_to_yaw(*(q * scale)) == pytest.approx(float(quaternion_to_yaw(*q)), abs=1e-9)


def test_yaw_of_non_planar_quaternion_matches_devkit() -> None:
    # The devkit's answer for ego_pose (qw, qx, qy, qz) = (203, 204, 205, 206) in
    # shared/fixtures/devkit-minimal.expected.json; the usual ZYX formula would give +1.58.
    assert float(quaternion_to_yaw(203.0, 204.0, 205.0, 206.0)) == pytest.approx(-3.139147670686722, abs=1e-12)
    assert float(quaternion_to_yaw(0.0, 0.0, 0.0, 0.0)) == 0.0
