"""One curated training split: the split stage's log assignment, val and test kept as they are,
the training tokens chosen by a strategy from every candidate of the train logs.

``train_pool`` rebuilds the split's candidates (its filter: one row per token under the
devkit's MAX-type label) restricted to the train logs; ``choose`` runs a strategy on them with
its own seed sub-stream; ``curated_table`` writes the result in the split table's layout, with
the type ids and the dominant-type mask recomputed under the split's rules for the new
training set (``make_split`` does the same for the uniform one).
"""

from __future__ import annotations

import enum
from typing import Optional, Sequence

import numpy as np
import pandas as pd

from cafe_ad.curation import strategies
from cafe_ad.curation.config import CurateConfig
from cafe_ad.outputs import SCENARIO_TYPE
from cafe_ad.scenarios.config import SplitConfig
from cafe_ad.scenarios.filter import ScenarioFilter, apply_filter, sample_uniform
from cafe_ad.scenarios.split import Split, label_types


class _Stream(enum.IntEnum):
    """Seed sub-streams, one per strategy (and one for the hard proxy's pool)."""

    UNIFORM = 1
    TYPE_CAP = 2
    BALANCED = 3
    DEDUP = 4
    HARD = 5
    HARD_PROXY_POOL = 6


def train_pool(metadata: pd.DataFrame, split_cfg: SplitConfig, held_out_logs: Sequence[str]) -> pd.DataFrame:
    """The training candidates: the split's filtered rows (one per token) outside the test/val logs,
    sorted by token."""
    table = apply_filter(metadata, ScenarioFilter.from_config(split_cfg.filter), split_cfg.seed)
    return table[~table["log_name"].isin(list(held_out_logs))].reset_index(drop=True)


def proxy_pool(pool: pd.DataFrame, cfg: CurateConfig) -> np.ndarray:
    """(N,) bool: the candidates the ``hard`` proxy is computed on (a seeded uniform sample)."""
    rng = np.random.default_rng([cfg.seed, _Stream.HARD_PROXY_POOL])
    return sample_uniform(np.ones(len(pool), bool), cfg.hard.proxy_pool, rng)


def choose(
    strategy: str,
    pool: pd.DataFrame,
    size: Optional[int],
    cfg: CurateConfig,
    proxy_score: Optional[np.ndarray] = None,
    split_train_tokens: Optional[Sequence[str]] = None,
) -> np.ndarray:
    """(N,) bool: the rows of ``pool`` the strategy trains on.

    ``uniform`` with ``split_train_tokens`` of that ``size`` is the split stage's own training
    set (the same law, and the models the train stage already fits); otherwise a fresh draw.
    """

    def rng(stream: _Stream) -> np.random.Generator:
        return np.random.default_rng([cfg.seed, stream])

    if strategy == "uniform":
        if split_train_tokens is not None:
            mine = pool["token"].isin(list(split_train_tokens)).to_numpy()
            if size is None or int(mine.sum()) == min(size, len(pool)):
                return mine
        return strategies.uniform(pool, size, rng(_Stream.UNIFORM))
    if strategy == "type_cap":
        return strategies.type_cap(pool, size, cfg.type_cap, rng(_Stream.TYPE_CAP))
    if strategy == "balanced":
        return strategies.balanced(pool, size, cfg.balanced_alpha, rng(_Stream.BALANCED))
    if strategy == "dedup":
        return strategies.dedup(pool, size, cfg.dedup, rng(_Stream.DEDUP))
    if strategy == "hard":
        if proxy_score is None or len(proxy_score) != len(pool):
            raise ValueError("the 'hard' strategy needs one proxy score per candidate (NaN = not scored)")
        return strategies.hard(pool, size, proxy_score, cfg.hard, rng(_Stream.HARD))
    raise ValueError(f"unknown strategy {strategy!r}")


def curated_table(split_table: pd.DataFrame, pool: pd.DataFrame, chosen: np.ndarray) -> pd.DataFrame:
    """The split table with its training rows replaced by ``pool[chosen]`` (SPLIT_COLUMNS, by token)."""
    held = split_table[split_table["split"] != Split.TRAIN.value]
    train = pool.loc[np.asarray(chosen, bool), ["token", "log_name", "map_name", "timestamp_us", SCENARIO_TYPE]]
    clash = set(train["log_name"]) & set(held["log_name"])
    if clash:
        raise ValueError(f"curated training rows come from held-out logs {sorted(clash)[:3]}")
    out = pd.concat(
        [
            held[["token", "log_name", "map_name", "timestamp_us", SCENARIO_TYPE, "split"]],
            train.assign(split=Split.TRAIN.value),
        ],
        ignore_index=True,
    )
    out = out.sort_values("token", kind="stable").reset_index(drop=True)
    return label_types(out)[0]
