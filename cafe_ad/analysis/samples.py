"""The fixed evaluation sample of the model analyses, drawn from the feature cache.

At most ``per_type`` samples per scenario type from the cache rows whose ``split`` is one of
``splits`` (val/test: data the model did not train on), uniformly with the sample seed, then
sorted by (type, token) so every run and every checkpoint sees the same samples in the same order.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterator, Sequence

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from cafe_ad.analysis.config import SampleConfig
from cafe_ad.features.containers import FeatureSample
from cafe_ad.features.store import INDEX_FILE, FeatureStore, table_to_samples
from cafe_ad.outputs import SCENARIO_TYPE


def draw_sample(index: pd.DataFrame, cfg: SampleConfig) -> pd.DataFrame:
    """Rows of the cache index (token, scenario_type, split, shard, row, ...) in the sample."""
    pool = index[index["split"].isin(list(cfg.splits))].sort_values([SCENARIO_TYPE, "token"], kind="stable")
    rng = np.random.default_rng(cfg.seed)
    keys = rng.random(len(pool))  # one uniform key per row: the per_type smallest keys are a uniform draw
    ranked = pool.assign(_key=keys).sort_values([SCENARIO_TYPE, "_key"], kind="stable")
    chosen = ranked.groupby(SCENARIO_TYPE, sort=True).head(cfg.per_type)
    return chosen.drop(columns="_key").sort_values([SCENARIO_TYPE, "token"], kind="stable").reset_index(drop=True)


def read_index(cache_dir: Path) -> pd.DataFrame:
    """The cache index (metadata, shard, row), or the shard metadata when the index is missing."""
    path = Path(cache_dir) / INDEX_FILE
    if path.exists():
        return pd.read_parquet(path)
    return FeatureStore(Path(cache_dir)).read_meta().to_pandas()


def load_samples(cache_dir: Path, rows: pd.DataFrame) -> list[FeatureSample]:
    """The samples of ``rows`` (shard, row), in the order of ``rows``; reads each shard once."""
    root = Path(cache_dir)
    out: dict[tuple[str, int], FeatureSample] = {}
    for shard, g in rows.groupby("shard", sort=True):
        table = pq.read_table(root / shard).take(g["row"].to_numpy(np.int64))
        for r, s in zip(g["row"].tolist(), table_to_samples(table)):
            out[(shard, r)] = s
    return [out[(s, r)] for s, r in zip(rows["shard"], rows["row"])]


def batches(samples: Sequence[FeatureSample], batch_size: int) -> Iterator:
    """Collated ``FeatureBatch`` es of consecutive samples."""
    from cafe_ad.features.dataset import collate_samples

    for i in range(0, len(samples), batch_size):
        yield collate_samples(samples[i : i + batch_size])
