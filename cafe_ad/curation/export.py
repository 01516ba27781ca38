"""One strategy's outputs, built and written as one folder.

``build`` runs a strategy on the training candidates and assembles what the ``curate`` stage
writes under ``<curate.out_dir>/<strategy>/``: the curated split table (the split stage's layout,
val/test rows the split stage's own), the candidates with their choice (the ``curation`` DuckDB
view), the manifest and the two token exports. ``write`` puts the folder in place atomically
(written under a temporary name, then renamed), so DVC never sees half a strategy.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import pandas as pd

from cafe_ad import outputs
from cafe_ad.curation.config import CurateConfig
from cafe_ad.curation.curate import choose, curated_table
from cafe_ad.curation.manifest import Manifest, ProxyCost, manifest
from cafe_ad.io import atomic_path, write_json, write_parquet
from cafe_ad.scenarios.split import Split
from cafe_ad.scenarios.token_files import write_scenario_filter, write_token_list


@dataclass(frozen=True)
class Curated:
    """What one strategy writes. table: SPLIT_TABLE_COLUMNS. candidates: CURATION_COLUMNS."""

    table: pd.DataFrame
    candidates: pd.DataFrame
    manifest: Manifest

    @property
    def train_tokens(self) -> list[str]:
        return self.table.loc[self.table["split"] == Split.TRAIN.value, outputs.TOKEN].tolist()


def build(
    strategy: str,
    split_table: pd.DataFrame,
    pool: pd.DataFrame,
    size: Optional[int],
    cfg: CurateConfig,
    tags: pd.DataFrame,
    static_types: Sequence[str],
    proxy_score: Optional[np.ndarray] = None,
    proxy_cost: Optional[ProxyCost] = None,
) -> Curated:
    """``split_table``: the split stage's table; ``pool``: ``curate.train_pool``'s candidates;
    ``tags``: every (token, scenario_type) row of the metadata (the static-tag share)."""
    t0 = time.perf_counter()
    split_train = split_table.loc[split_table["split"] == Split.TRAIN.value, outputs.TOKEN]
    chosen = choose(strategy, pool, size, cfg, proxy_score, split_train)
    table = curated_table(split_table, pool, chosen)
    seconds = time.perf_counter() - t0  # the strategy's own cost; the proxy is timed apart
    score = np.full(len(pool), np.nan) if proxy_score is None else np.asarray(proxy_score, np.float64)
    candidates = pd.DataFrame(
        {
            "strategy": strategy,
            outputs.TOKEN: pool[outputs.TOKEN].to_numpy(),
            outputs.LOG_NAME: pool[outputs.LOG_NAME].to_numpy(),
            outputs.SCENARIO_TYPE: pool[outputs.SCENARIO_TYPE].to_numpy(),
            "in_split": np.asarray(chosen, bool),
            "proxy_score": score,
        }
    )[list(outputs.CURATION_COLUMNS)]
    train = table[table["split"] == Split.TRAIN.value]
    doc = manifest(strategy, train, len(pool), tags, static_types, seconds, proxy_cost)
    return Curated(table, candidates, doc)


def write(folder: Path, curated: Curated) -> None:
    """Write the strategy's folder whole (``folder`` replaced atomically)."""
    header = (
        f"curated training split, strategy {curated.manifest.strategy}: {curated.manifest.size} tokens (cafe-ad curate)"
    )
    with atomic_path(Path(folder)) as tmp:
        tmp.mkdir(parents=True)
        write_parquet(tmp / outputs.CURATED_SPLIT_FILE, curated.table)
        write_parquet(tmp / outputs.CURATED_CANDIDATES_FILE, curated.candidates)
        write_json(tmp / outputs.CURATION_MANIFEST_FILE, curated.manifest.to_json())
        write_token_list(tmp / outputs.TOKEN_LIST_FILE, curated.train_tokens, header)
        write_scenario_filter(tmp / outputs.SCENARIO_FILTER_FILE, curated.train_tokens)
