"""The extract stage on small logs: counts vs direct SQL, corrupt logs, strict mode, descriptors."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import pandas as pd
import pytest

from cafe_ad.cli import main
from cafe_ad.scenarios.descriptors import EGO_LENGTH_M, EGO_REAR_AXLE_TO_CENTER_M
from cafe_ad.scenarios.metadata import scenario_digest
from tests.support.scenario_logs import Box, write_log, write_params

# 6 scenes of 20 frames: the devkit keeps scenes 3 and 4 by name, i.e. frames 40..79.
VALID = range(40, 80)

VALID_SCENES_SQL = """
WITH o AS (SELECT token, ROW_NUMBER() OVER (ORDER BY name) AS r FROM scene), n AS (SELECT COUNT(*) c FROM scene)
SELECT st.type, COUNT(DISTINCT lp.token) FROM scenario_tag st JOIN lidar_pc lp ON lp.token = st.lidar_pc_token
JOIN o ON o.token = lp.scene_token CROSS JOIN n WHERE o.r >= 3 AND o.r < n.c - 1 GROUP BY st.type"""


def _three_logs(logs_dir: Path) -> None:
    write_log(
        logs_dir / "log-a.db",
        tags={
            10: ["stationary"],
            45: ["stationary", "high_magnitude_speed"],
            46: ["stationary", "stationary"],
            60: ["changing_lane"],
        },
    )
    write_log(
        logs_dir / "log-b.db",
        tags={41: ["stationary"], 50: ["high_magnitude_speed"], 79: ["stationary"], 80: ["stationary"]},
        map_version="us-ma-boston",
    )
    write_log(logs_dir / "log-c.db", tags={f: ["high_magnitude_speed"] for f in range(40, 70, 3)})


def _run(tmp_path: Path, **extract) -> int:
    p = write_params(tmp_path / "params.yaml", tmp_path / "root", extract={"workers": 2, **extract})
    return main(["extract", "--params", str(p), "--out-root", str(tmp_path)])


def test_counts_equal_direct_sql(tmp_path: Path, logs_dir: Path) -> None:
    _three_logs(logs_dir)
    assert _run(tmp_path) == 0
    expected: dict[str, int] = {}
    for db in sorted(logs_dir.glob("*.db")):
        with sqlite3.connect(db) as con:
            for t, n in con.execute(VALID_SCENES_SQL):
                expected[t] = expected.get(t, 0) + n
    stats = json.loads((tmp_path / "reports/scenario_stats.json").read_text())
    assert stats["counts"] == expected == {"stationary": 4, "high_magnitude_speed": 12, "changing_lane": 1}
    assert stats["logs_read"] == 3 and stats["logs_skipped"] == 0
    table = pd.read_parquet(tmp_path / "data/scenarios/scenarios.parquet")
    assert len(table) == 17 and table.groupby("token").ngroups == stats["num_tokens"] == 16
    # frame 45 of log-a has two types: two rows, the MAX one flagged
    two = table[table["num_types_at_token"] == 2]
    assert sorted(two["scenario_type"]) == ["high_magnitude_speed", "stationary"]
    assert two.set_index("scenario_type")["is_max_type"].to_dict() == {
        "high_magnitude_speed": False,
        "stationary": True,
    }
    assert table.groupby("token")["is_max_type"].sum().eq(1).all()
    logs = pd.read_parquet(tmp_path / "data/scenarios/logs.parquet").set_index("log_name")
    assert logs.loc["log-a", "num_tags"] == 6 and logs.loc["log-a", "num_scenarios"] == 4
    assert logs.loc["log-b", "map_name"] == "us-ma-boston" and logs["error"].isna().all()
    assert (tmp_path / "reports/long_tail.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_scenario_digests_identify_the_tagged_scenarios(tmp_path: Path, logs_dir: Path) -> None:
    """Per log and over the root: the digest of the (token, type) rows, whatever their order; a
    root with one tag moved differs in that log's digest and the root's, not in the others."""
    _three_logs(logs_dir)
    assert _run(tmp_path) == 0
    table = pd.read_parquet(tmp_path / "data/scenarios/scenarios.parquet")
    logs = pd.read_parquet(tmp_path / "data/scenarios/logs.parquet").set_index("log_name")
    for name, rows in table.groupby("log_name"):
        shuffled = rows.sample(frac=1.0, random_state=0)
        assert logs.loc[name, "scenarios_digest"] == scenario_digest(
            shuffled["token"].to_numpy(object), shuffled["scenario_type"].to_numpy(object)
        )
    stats = json.loads((tmp_path / "reports/scenario_stats.json").read_text())
    assert stats["scenarios_digest"] == scenario_digest(
        table["token"].to_numpy(object), table["scenario_type"].to_numpy(object)
    )
    assert len(set(logs["scenarios_digest"])) == 3

    other = tmp_path / "other"
    write_log(logs_dir / "log-c.db", tags={f: ["high_magnitude_speed"] for f in range(41, 70, 3)})
    other.mkdir()
    p = write_params(other / "params.yaml", tmp_path / "root", extract={"workers": 1})
    assert main(["extract", "--params", str(p), "--out-root", str(other)]) == 0
    moved = pd.read_parquet(other / "data/scenarios/logs.parquet").set_index("log_name")["scenarios_digest"]
    assert (moved == logs["scenarios_digest"]).to_dict() == {"log-a": True, "log-b": True, "log-c": False}
    assert (
        json.loads((other / "reports/scenario_stats.json").read_text())["scenarios_digest"] != stats["scenarios_digest"]
    )


def test_corrupt_logs_are_skipped_and_counted(tmp_path: Path, logs_dir: Path, capsys) -> None:
    _three_logs(logs_dir)
    (logs_dir / "garbage.db").write_bytes(b"not a database at all" * 10)
    good = (logs_dir / "log-c.db").read_bytes()
    (logs_dir / "truncated.db").write_bytes(good[: len(good) // 2])
    assert _run(tmp_path) == 0
    err = capsys.readouterr().err
    assert "garbage.db" in err and "truncated.db" in err
    stats = json.loads((tmp_path / "reports/scenario_stats.json").read_text())
    assert stats["logs_read"] == 3 and stats["logs_skipped"] == 2
    assert sorted(Path(s["log"]).name for s in stats["skipped_logs"]) == ["garbage.db", "truncated.db"]
    logs = pd.read_parquet(tmp_path / "data/scenarios/logs.parquet").set_index("log_name")
    assert logs["error"].notna().sum() == 2 and logs.loc["garbage", "error"]


def test_strict_mode_fails_naming_the_file(tmp_path: Path, logs_dir: Path, capsys) -> None:
    _three_logs(logs_dir)
    (logs_dir / "garbage.db").write_bytes(b"x" * 500)
    assert _run(tmp_path, strict=True) == 1
    assert "garbage.db" in capsys.readouterr().err
    assert not (tmp_path / "data/scenarios/scenarios.parquet").exists()


def test_descriptors_in_the_table(tmp_path: Path, logs_dir: Path) -> None:
    ahead = 20.0 + EGO_REAR_AXLE_TO_CENTER_M  # 20 m ahead of the ego box centre
    speed = [0.0] * 50 + [5.0] * 70  # still until frame 50, then 5 m/s
    write_log(
        logs_dir / "d.db",
        speed=speed,
        tags={42: ["stationary"], 60: ["following_lane_with_lead"]},
        objects=[
            Box(42, "pedestrian", 10.0, 8.0),
            Box(42, "vehicle", 60.0 + EGO_REAR_AXLE_TO_CENTER_M, 0.0),
            Box(60, "vehicle", ahead, 0.5, length=4.0, speed=4.0),
            Box(60, "barrier", 5.0, -4.0),
        ],
    )
    assert _run(tmp_path) == 0
    t = pd.read_parquet(tmp_path / "data/scenarios/scenarios.parquet").set_index("scenario_type")
    still, follow = t.loc["stationary"], t.loc["following_lane_with_lead"]
    assert still["ego_speed_mps"] == 0.0 and follow["ego_speed_mps"] == 5.0
    assert (still["num_pedestrians"], still["num_vehicles"]) == (1, 0)  # the 60 m vehicle is not counted
    assert still["has_lead"] and still["lead_gap_m"] == pytest.approx(60.0 - EGO_LENGTH_M / 2 - 2.0)
    assert follow["has_lead"] and follow["lead_gap_m"] == pytest.approx(20.0 - EGO_LENGTH_M / 2 - 2.0)
    assert follow["lead_speed_mps"] == 4.0 and follow["num_static"] == 1 and follow["num_vehicles"] == 1
    # frame 42: 8 s later (frame 119 is the log end, 3.85 s) the ego has moved -> it moves
    assert still["expert_moves"] and follow["expert_moves"]
    assert still["light_status"] == "unknown" and pd.isna(still["intersection_distance_m"])  # no map root
