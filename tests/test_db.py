"""DuckDB views over the stage outputs and ``cafe-ad sql`` answering the README queries."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from cafe_ad.cli import main
from cafe_ad.db import connect, sqlite_extension_path, views
from cafe_ad.scenarios.queries import QUERIES
from tests.support.scenario_logs import write_params, write_tagged_logs

Q = {q.name: q.sql for q in QUERIES}


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    r = tmp_path_factory.mktemp("outputs")
    logs = r / "root/nuplan-v1.1/splits/mini"
    write_tagged_logs(logs, 5)
    p = write_params(
        r / "params.yaml", r / "root", extract={"workers": 1}, split={"test_log_fraction": 0.2, "val_log_fraction": 0.2}
    )
    assert main(["extract", "--params", str(p), "--out-root", str(r)]) == 0
    assert main(["split", "--params", str(p), "--out-root", str(r)]) == 0
    return r


def _sql(root: Path, name: str, tmp_path: Path) -> pd.DataFrame:
    out = tmp_path / f"{name}.csv"
    assert main(["sql", "--root", str(root), Q[name], "--csv", str(out)]) == 0
    return pd.read_csv(out)


def test_views_exist_only_for_outputs(root: Path, tmp_path: Path) -> None:
    assert views(connect(root)) == ["dominant", "logs", "scenarios", "split", "types"]
    assert views(connect(tmp_path)) == []


def test_type_counts_and_per_log(root: Path, tmp_path: Path) -> None:
    sc = pd.read_parquet(root / "data/scenarios/scenarios.parquet")
    got = _sql(root, "type_counts", tmp_path).set_index("scenario_type")["n"]
    assert got.to_dict() == sc["scenario_type"].value_counts().to_dict()
    per_log = _sql(root, "per_log", tmp_path).set_index("log_name")
    assert per_log["n"].to_dict() == sc.groupby("log_name").size().to_dict()
    assert per_log["types"].to_dict() == sc.groupby("log_name")["scenario_type"].nunique().to_dict()


def test_dominant_and_split_sizes(root: Path, tmp_path: Path) -> None:
    dom = json.loads((root / "data/split/dominant_types.json").read_text())
    got = _sql(root, "dominant", tmp_path)
    assert sorted(got["scenario_type"]) == dom["dominant_types"]
    split = pd.read_parquet(root / "data/split/split.parquet")
    sizes = _sql(root, "split_sizes", tmp_path).set_index("scenario_type")
    assert (
        sizes["train"].to_dict()
        == split[split["split"] == "train"]["scenario_type"].value_counts().reindex(sizes.index, fill_value=0).to_dict()
    )
    con = connect(root)
    types = con.sql("SELECT scenario_type, type_id FROM types").fetchall()
    assert dict(types) == json.loads((root / "data/split/scenario_types.json").read_text())


def test_static_speed_and_pedestrians(root: Path, tmp_path: Path) -> None:
    sc = pd.read_parquet(root / "data/scenarios/scenarios.parquet")
    hist = _sql(root, "static_speed", tmp_path).set_index("speed_bin_mps")["n"]
    static = sc[sc["scenario_type"].str.startswith("stationary")]
    assert hist.to_dict() == static["ego_speed_mps"].astype(int).value_counts().to_dict()
    peds = _sql(root, "many_pedestrians", tmp_path)
    want = sc[sc["is_max_type"] & (sc["num_pedestrians"] >= 5)]
    assert len(peds) == min(10, len(want)) and len(want) > 0
    assert peds["num_pedestrians"].max() == want["num_pedestrians"].max() == 7


def test_sql_prints_an_aligned_table_and_writes_parquet(root: Path, tmp_path: Path, capsys) -> None:
    assert main(["sql", "--root", str(root), "SELECT log_name, num_scenarios FROM logs ORDER BY 1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["log_name", "num_scenarios"] and set(lines[1]) <= {"-", " "}
    assert len(lines) == 7 and len({len(l) for l in lines[2:]}) == 1
    out = tmp_path / "x.parquet"
    assert main(["sql", "--root", str(root), "SELECT * FROM split", "--parquet", str(out)]) == 0
    assert pq.read_table(out).num_rows == pq.read_table(root / "data/split/split.parquet").num_rows
    assert main(["sql", "--root", str(root), "SELECT * FROM no_such_view"]) == 1


def test_features_view_keeps_scalar_columns(tmp_path: Path) -> None:
    (tmp_path / "data/cache").mkdir(parents=True)
    pq.write_table(
        pa.table({"token": ["a", "b"], "n_agents": [3, 4], "points": [[1.0, 2.0], [3.0]]}),
        tmp_path / "data/cache/shard-0.parquet",
    )
    con = connect(tmp_path)
    cols = con.sql("SELECT * FROM features").columns
    assert cols == ["token", "n_agents"]


@pytest.mark.skipif(sqlite_extension_path() is None, reason="duckdb-ext-sqlite not installed")
def test_attach_raw_logs(root: Path) -> None:
    con = connect(root, attach_logs=True)
    catalogs = con.sql("SELECT catalog, file FROM log_dbs ORDER BY file").fetchall()
    assert len(catalogs) == 5
    n_tags = sum(con.sql(f"SELECT count(*) FROM {c}.scenario_tag").fetchone()[0] for c, _ in catalogs)
    logs = pd.read_parquet(root / "data/scenarios/logs.parquet")
    assert n_tags == logs["num_tags"].sum()
