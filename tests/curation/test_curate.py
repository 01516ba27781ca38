"""Curated split tables: the split's held-out logs untouched, training rows from the train logs only."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cafe_ad.curation.config import CurateConfig, CurateRunsConfig, DedupConfig, HardConfig
from cafe_ad.curation.curate import choose, curated_table, proxy_pool, train_pool
from cafe_ad.curation.manifest import manifest
from cafe_ad.scenarios.split import SPLIT_COLUMNS, make_split
from tests.curation.test_strategies import pool_of
from tests.scenarios.test_split import CFG, _metadata

CUR = CurateConfig(
    strategies=("uniform", "type_cap", "balanced", "dedup", "hard"),
    size=None,
    seed=0,
    type_cap=10,
    balanced_alpha=1.0,
    dedup=DedupConfig(5.0, 1.0, 0.5, 1),
    hard=HardConfig(0.5, 4.0, 50, "pdm_closed", "nonreactive", 1),
    out_dir="data/curate",
    runs=CurateRunsConfig(("uniform",), ("pluto",), ("pluto",), ("random",), ("nonreactive",), "data/curated_runs"),
)


def _world():
    """Split metadata with the descriptors the strategies read (one table, one tag per token)."""
    md = _metadata()
    desc = pool_of({"x": len(md)}).drop(columns=["token", "log_name", "map_name", "timestamp_us", "scenario_type"])
    md = md.join(desc)
    res = make_split(md, dataclasses.replace(CFG, train_size=100), None)
    return md, res


@pytest.mark.parametrize("strategy", CUR.strategies)
def test_curated_splits_keep_val_test_and_stay_log_disjoint(strategy):
    md, res = _world()
    held = [*res.report.test_logs, *res.report.val_logs]
    pool = train_pool(md, CFG, held)
    assert not set(pool["log_name"]) & set(held)
    train_tokens = res.table.loc[res.table["split"] == "train", "token"]
    score = np.where(proxy_pool(pool, CUR), np.linspace(0, 1, len(pool)), np.nan)
    mask = choose(strategy, pool, 100, CUR, score, train_tokens)
    table = curated_table(res.table, pool, mask)
    assert list(table.columns) == list(SPLIT_COLUMNS)
    for part in ("val", "test"):
        assert (
            table.loc[table["split"] == part, "token"].tolist()
            == res.table.loc[res.table["split"] == part, "token"].tolist()
        )
    logs = {p: set(table.loc[table["split"] == p, "log_name"]) for p in ("train", "val", "test")}
    assert not (logs["train"] & logs["val"]) and not (logs["train"] & logs["test"])
    assert (table["split"] == "train").sum() == mask.sum() <= 100
    assert table["token"].is_unique and table["token"].is_monotonic_increasing
    if strategy == "uniform":  # the split's own training set
        assert set(table.loc[table["split"] == "train", "token"]) == set(train_tokens)


def test_manifest_counts_and_dominant_rule():
    md, res = _world()
    train = res.table[res.table["split"] == "train"]
    m = manifest("uniform", train, 300, md[["token", "scenario_type"]], ["stationary"], 0.1)
    assert m.size == len(train) and sum(m.counts.values()) == len(train)
    assert m.dominant_types == tuple(sorted(res.dominant["dominant_types"]))
    assert m.static_share == pytest.approx((train["scenario_type"] == "stationary").mean())
    assert m.to_json()["strategy"] == "uniform"


def test_hard_needs_its_proxy():
    md, res = _world()
    pool = train_pool(md, CFG, [*res.report.test_logs, *res.report.val_logs])
    with pytest.raises(ValueError, match="proxy score"):
        choose("hard", pool, 10, CUR)
