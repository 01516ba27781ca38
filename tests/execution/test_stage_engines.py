"""extract, cache and evaluate give the same bytes with ``executor.kind`` local and ray, and a
stage's exit status follows the failure share (a task that raises in every attempt)."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest
import yaml

from cafe_ad import outputs
from cafe_ad.cli import main
from cafe_ad.config import read_yaml
from cafe_ad.nuplan.map_io import write_map_root
from cafe_ad.nuplan.map_layers import LOCATIONS
from cafe_ad.nuplan.roots import DataConfig
from cafe_ad.stages import extract
from cafe_ad.stages.cache import build_cache
from tests.execution import tasks
from tests.sim import world
from tests.sim.test_metrics_log_replay import N_FRAMES, _straight
from tests.support import scenario_logs
from tests.support.feature_world import PARAMS, build_map, feature_config, split_rows
from tests.support.feature_world import write_log as write_feature_log

KINDS = ("local", "ray")
EXECUTOR = {"ray": {"kind": "ray"}, "local": {"kind": "local"}}


@pytest.fixture(scope="module", autouse=True)
def _ray(ray_session):  # every test here compares with Ray: one session for the module
    return ray_session


def _tree(root: Path, rels: list[str]) -> dict[str, bytes]:
    return {rel: (root / rel).read_bytes() for rel in rels}


@pytest.fixture
def extract_root(tmp_path: Path) -> Path:
    logs = tmp_path / "root" / "nuplan-v1.1" / "splits" / "mini"
    logs.mkdir(parents=True)
    scenario_logs.write_log(logs / "log-a.db", tags={45: ["stationary", "high_magnitude_speed"], 60: ["changing_lane"]})
    scenario_logs.write_log(logs / "log-b.db", tags={50: ["high_magnitude_speed"]}, map_version="us-ma-boston")
    scenario_logs.write_log(logs / "log-c.db", tags={f: ["high_magnitude_speed"] for f in range(40, 70, 3)})
    (logs / "log-d.db").write_bytes(b"not a database" * 20)  # a format error: a row, not a task failure
    return tmp_path / "root"


def _extract(tmp_path: Path, root: Path, out: str, **executor) -> int:
    params = scenario_logs.write_params(
        tmp_path / f"{out}.yaml", root, extract={"workers": 2}, executor={"max_retries": 1, **executor}
    )
    return main(["extract", "--params", str(params), "--out-root", str(tmp_path / out)])


EXTRACT_OUT = [str(outputs.SCENARIOS), str(outputs.LOGS), str(outputs.SCENARIO_STATS)]


def test_extract_is_the_same_on_both_engines(tmp_path, extract_root):
    for kind in KINDS:
        assert _extract(tmp_path, extract_root, kind, kind=kind) == 0
    assert _tree(tmp_path / "local", EXTRACT_OUT) == _tree(tmp_path / "ray", EXTRACT_OUT)
    assert json.loads((tmp_path / "local" / outputs.SCENARIO_STATS).read_text())["logs_skipped"] == 1


@pytest.mark.parametrize("kind", KINDS)
def test_extract_exit_status_follows_the_failure_share(kind, tmp_path, extract_root, monkeypatch, capsys):
    monkeypatch.setattr(extract, "_read_one", tasks.extract_or_raise)
    ledger = outputs.SCENARIOS.parent / outputs.TASK_LEDGER_FILE
    assert _extract(tmp_path, extract_root, "tolerant", kind=kind, max_failure_share=0.3) == 0
    (f,) = json.loads((tmp_path / "tolerant" / ledger).read_text())["failures"]
    assert f["key"].endswith("log-b.db") and f["error_type"] == "RuntimeError" and f["attempts"] == 2
    logs = pd.read_parquet(tmp_path / "tolerant" / outputs.LOGS).set_index("log_name")
    assert logs.loc["log-b", "error"] == f"RuntimeError: {f['message']}"  # recorded as a skipped log
    capsys.readouterr()
    assert _extract(tmp_path, extract_root, "strict", kind=kind, max_failure_share=0.1) == 1
    assert "log-b.db" in capsys.readouterr().err and (tmp_path / "strict" / ledger).exists()


@pytest.fixture
def cache_root(tmp_path):
    """Two logs and a split table with an unknown token and a missing log (as the cache tests)."""
    data = tmp_path / "nuplan"
    base = build_map()
    write_map_root(
        data / "maps", [replace(base, location=l.name, version=l.version, epsg=l.epsg) for l in LOCATIONS.values()]
    )
    (data / "logs").mkdir(parents=True)
    rows = []
    for name in ("log-a", "log-b"):
        tokens = write_feature_log(data / "logs" / f"{name}.db", n_frames=80)
        rows.append(split_rows(name, tokens[20:40:2], split="train"))
    rows.append(split_rows("log-z", ["cd" * 8], split="train"))
    pd.concat(rows).to_parquet(tmp_path / "split.parquet")
    dcfg = DataConfig(nuplan_root=None, synthetic_root=str(data), maps_version="nuplan-maps-v1.0", db_glob="logs/*.db")
    return tmp_path, dcfg


def test_cache_is_the_same_on_both_engines(cache_root, local_cfg, ray_cfg):
    tmp_path, dcfg = cache_root
    trees = []
    for kind, executor in (("local", local_cfg), ("ray", ray_cfg)):
        cfg = feature_config(split_path=str(tmp_path / "split.parquet"), out_dir=str(tmp_path / kind), shard_size=4)
        summary = build_cache(cfg, dcfg, workers=2, executor=executor)
        assert summary.samples_built == 20 and summary.samples_failed == 1
        root = tmp_path / kind
        trees.append({str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*.parquet"))})
    assert trees[0] == trees[1] and len(trees[0]) > 3


@pytest.fixture
def eval_root(tmp_path):
    """The simulator tests' world: two logs and a hand-written hard split of three scenarios."""
    data = tmp_path / "nuplan"
    world.write_root(data / "maps")
    rows = []
    for name, spec in (("straight", _straight(N_FRAMES)), ("curvy", world.curvy_expert(N_FRAMES))):
        db = data / "nuplan-v1.1" / "splits" / "test" / f"{name}.db"
        db.parent.mkdir(parents=True, exist_ok=True)
        tokens = world.write_log(db, spec)
        rows += [(tokens[60], name, "changing_lane"), (tokens[80], name, "high_magnitude_speed")]
    hard = pd.DataFrame(rows, columns=list(outputs.SCENARIO_KEY))
    hard["timestamp_us"] = 0
    params = read_yaml(PARAMS)
    params["data"].update(nuplan_root=None, synthetic_root=str(data))
    params["scenario"]["duration_s"] = 6.0  # short drives: the engines, not the planner, are under test
    for kind in KINDS:
        (tmp_path / kind / outputs.mined_split_path("hard")).parent.mkdir(parents=True)
        hard.to_parquet(tmp_path / kind / outputs.mined_split_path("hard"))
        doc = {**params, "executor": {**params["executor"], **EXECUTOR[kind]}}
        (tmp_path / f"{kind}.yaml").write_text(yaml.safe_dump(doc))
    return tmp_path


def test_evaluate_rows_are_the_same_on_both_engines(eval_root):
    tables, docs = [], []
    for kind in KINDS:
        out = eval_root / kind
        args = ["--planner", "idm", "--observation", "nonreactive", "--split", "hard", "--workers", "2"]
        rc = main(
            ["evaluate", *args, "--params", str(eval_root / f"{kind}.yaml"), "--out-root", str(out), "--no-progress"]
        )
        assert rc == 0
        tables.append(pd.read_parquet(out / outputs.eval_table_path("idm", "nonreactive", "hard")))
        docs.append(json.loads((out / outputs.eval_report_path("idm", "nonreactive", "hard")).read_text()))
    assert len(tables[0]) == 4 and (tables[0]["status"] == "ok").all()
    cols = [c for c in tables[0].columns if c != "wall_s"]  # seconds spent: the one column that may differ
    pd.testing.assert_frame_equal(tables[0][cols], tables[1][cols])
    assert docs[0] == docs[1]
