"""Parquet shards: store then load gives identical arrays; metadata readable alone."""

from __future__ import annotations

import dataclasses

import duckdb
import numpy as np
import pyarrow.parquet as pq
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cafe_ad.features.containers import sample_arrays
from cafe_ad.features.store import FeatureStore, SampleFailure, shard_failures, write_shard


def assert_same(a, b):
    assert a.meta == b.meta
    xa, xb = sample_arrays(a), sample_arrays(b)
    assert xa.keys() == xb.keys()
    for k in xa:
        assert xa[k].dtype == xb[k].dtype and xa[k].shape == xb[k].shape, k
        np.testing.assert_array_equal(xa[k], xb[k], err_msg=k)


sizes = st.tuples(st.integers(0, 6), st.integers(0, 8), st.integers(0, 3), st.integers(0, 3), st.integers(0, 5))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(shapes=st.lists(sizes, min_size=1, max_size=5), cost=st.booleans(), rg=st.integers(1, 3))
def test_store_then_load_is_identical(tmp_path_factory, make_sample, shapes, cost, rg):
    tmp = tmp_path_factory.mktemp("store")
    samples = [make_sample(i, *s, seed=i, cost_px=4 if cost else None) for i, s in enumerate(shapes)]
    store = FeatureStore(tmp)
    write_shard(store.shards_dir / "log-0000.parquet", samples, [], row_group_size=rg)
    back = [s for ref in store.row_groups() for s in store.read_row_group(ref)]
    assert len(back) == len(samples)
    for a, b in zip(samples, back):
        assert_same(a, b)
    assert len(store.row_groups()) == -(-len(samples) // rg)


def test_failures_index_and_duckdb_metadata(tmp_path, make_sample):
    store = FeatureStore(tmp_path)
    s = [make_sample(i, 2, 3, 1, 1, 2, seed=i, split=("train", "val")[i % 2]) for i in range(4)]
    write_shard(store.shards_dir / "a-0000.parquet", s[:3], [SampleFailure("ff" * 8, "KeyError: x")], 2)
    write_shard(store.shards_dir / "b-0000.parquet", s[3:], [], 2)
    assert shard_failures(store.shards_dir / "a-0000.parquet") == [SampleFailure("ff" * 8, "KeyError: x")]
    index = pq.read_table(store.write_index()).to_pandas()
    assert list(index["token"]) == [x.meta.token for x in s]
    assert list(index["row"]) == [0, 1, 2, 0]
    rows = duckdb.sql(
        f"SELECT split, count(*) AS n FROM read_parquet('{store.shard_glob}') GROUP BY split ORDER BY split"
    ).fetchall()
    assert rows == [("train", 2), ("val", 2)]


def test_invalid_sample_is_rejected(tmp_path, make_sample):
    s = make_sample(0, 2, 3, 1, 1, 2, seed=0)
    bad = dataclasses.replace(s, agents=dataclasses.replace(s.agents, heading=s.agents.heading.astype(np.float64)))
    with pytest.raises(ValueError, match="agents.heading"):
        write_shard(tmp_path / "x.parquet", [bad], [], 1)
    assert not (tmp_path / "x.parquet").exists()
