"""The cache stage: resumable shards, failures counted, index and summary."""

from __future__ import annotations

from dataclasses import replace

import pandas as pd
import pyarrow.parquet as pq
import pytest

from cafe_ad.execution import load_executor_config
from cafe_ad.features.store import FeatureStore
from cafe_ad.nuplan.map_io import write_map_root
from cafe_ad.nuplan.map_layers import LOCATIONS
from cafe_ad.nuplan.roots import DataConfig
from cafe_ad.outputs import CacheSummary
from cafe_ad.stages.cache import build_cache
from tests.support.feature_world import PARAMS, build_map, feature_config, split_rows, write_log

LOCAL = load_executor_config(PARAMS)  # params.yaml's executor: local


@pytest.fixture
def root(tmp_path):
    """A data root with 3 logs (one corrupt) and a split table with an unknown token."""
    data = tmp_path / "nuplan"
    base = build_map()
    write_map_root(
        data / "maps", [replace(base, location=l.name, version=l.version, epsg=l.epsg) for l in LOCATIONS.values()]
    )
    logs = data / "logs"
    logs.mkdir(parents=True)
    rows = []
    for name in ("log-a", "log-b"):
        tokens = write_log(logs / f"{name}.db", n_frames=80)
        rows.append(split_rows(name, tokens[20:40:2], split="train" if name == "log-a" else "val"))
    (logs / "log-c.db").write_bytes(b"not a database at all" * 10)
    rows.append(split_rows("log-c", ["cd" * 8, "ce" * 8], split="train"))
    rows.append(split_rows("log-a", ["ab" * 8], split="train"))  # not a frame of log-a
    split = tmp_path / "split.parquet"
    pd.concat(rows).to_parquet(split)
    cfg = feature_config(split_path=str(split), out_dir=str(tmp_path / "cache"), shard_size=4, row_group_size=2)
    dcfg = DataConfig(nuplan_root=None, synthetic_root=str(data), maps_version="nuplan-maps-v1.0", db_glob="logs/*.db")
    return cfg, dcfg


def _shard_bytes(store):
    return {p.name: p.read_bytes() for p in store.shard_paths()}


def test_failures_are_counted_and_do_not_stop_the_stage(root):
    cfg, dcfg = root
    summary = build_cache(cfg, dcfg, workers=1, executor=LOCAL)
    assert summary.samples_requested == 23
    assert summary.samples_built == 20 and summary.samples_failed == 3
    assert summary.samples_by_split == {"train": 10, "val": 10}
    reasons = summary.failures_by_reason
    assert sum(reasons.values()) == 3 and any("NuPlanFormatError" in r for r in reasons)
    assert CacheSummary.read(FeatureStore(cfg.out_dir).root) == summary  # the typed summary reads back
    index = pq.read_table(FeatureStore(cfg.out_dir).root / "index.parquet").to_pandas()
    assert len(index) == 20 and index["token"].is_unique


def test_killed_run_resumes_to_the_same_shards(root, tmp_path):
    cfg, dcfg = root
    build_cache(cfg, dcfg, workers=1, executor=LOCAL)
    store = FeatureStore(cfg.out_dir)
    reference = _shard_bytes(store)
    # a killed run: some shards missing, a half-written temporary left behind
    victims = sorted(reference)[1::2]
    for name in victims:
        (store.shards_dir / name).unlink()
    (store.shards_dir / f".{victims[0]}.12345.tmp").write_bytes(b"PAR1 half")
    survivors = {p.name: p.stat().st_mtime_ns for p in store.shard_paths()}
    summary = build_cache(cfg, dcfg, workers=2, executor=LOCAL)
    assert _shard_bytes(store) == reference
    assert {n: (store.shards_dir / n).stat().st_mtime_ns for n in survivors} == survivors  # skipped
    assert summary.samples_built == 20 and summary.samples_failed == 3


def test_same_params_same_bytes(root, tmp_path):
    cfg, dcfg = root
    build_cache(cfg, dcfg, workers=1, executor=LOCAL)
    first = _shard_bytes(FeatureStore(cfg.out_dir))
    cfg2 = replace(cfg, out_dir=str(tmp_path / "cache2"))
    build_cache(cfg2, dcfg, workers=2, executor=LOCAL)
    assert _shard_bytes(FeatureStore(cfg2.out_dir)) == first
