"""A scenario filter with the semantics of nuplan-devkit's scenario builder.

``apply_filter`` reproduces what ``NuPlanScenarioBuilder`` does with a ``ScenarioFilter``:
1. keep the rows (one per token and tag type) that pass the type, map, token and log selections;
2. keep **one row per token**: the devkit's SQL groups by token and takes ``MAX(st.type)`` over
   the tags that passed the type filter, i.e. the alphabetically largest allowed type;
3. ``num_per_type``: keep at most that many scenarios per type, sampled uniformly (seeded).
The result is sorted by token, so the same table, filter and seed give the same rows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc

from cafe_ad.outputs import SCENARIO_TYPE
from cafe_ad.scenarios.config import FilterConfig

# Sub-streams of the split seed, so each random choice is independent of the others.
RNG_NUM_PER_TYPE = 1


@dataclass(frozen=True)
class ScenarioFilter:
    """Which scenarios to keep; None = no restriction on that field.

    Attributes:
        scenario_types: allowed types. num_per_type: cap per type (uniform sample).
        map_names: allowed map names (log.map_version). scenario_tokens: allowed tokens (hex).
        log_names: allowed log names (db file name without .db).
    """

    scenario_types: Optional[tuple[str, ...]] = None
    num_per_type: Optional[int] = None
    map_names: Optional[tuple[str, ...]] = None
    scenario_tokens: Optional[tuple[str, ...]] = None
    log_names: Optional[tuple[str, ...]] = None

    @staticmethod
    def from_config(cfg: FilterConfig) -> "ScenarioFilter":
        return ScenarioFilter(cfg.scenario_types, cfg.num_per_type, cfg.map_names, cfg.scenario_tokens, cfg.log_names)


def _isin(col: pd.Series, allowed: Optional[tuple[str, ...]]) -> np.ndarray:
    if allowed is None:
        return np.ones(len(col), bool)
    return col.isin(list(allowed)).to_numpy()


def one_row_per_token(table: pd.DataFrame) -> pd.DataFrame:
    """Collapse (token, type) rows to one row per token with the devkit's MAX(type) label.

    Sorted by token. Sorting runs in Arrow (C++), which keeps 1M rows at well under a second.
    """
    keys = pa.table(
        {
            "token": pa.array(table["token"].to_numpy(dtype=object), pa.string()),
            "type": pa.array(table[SCENARIO_TYPE].to_numpy(dtype=object), pa.string()),
        }
    )
    order = pc.sort_indices(keys, sort_keys=[("token", "ascending"), ("type", "ascending")]).to_numpy()
    tok = keys.column("token").take(order).to_numpy(zero_copy_only=False)
    last = np.r_[tok[1:] != tok[:-1], True] if len(tok) else np.zeros(0, bool)
    return table.iloc[order[last]].reset_index(drop=True)


def sample_per_group(groups: np.ndarray, limit: int, rng: np.random.Generator) -> np.ndarray:
    """(N,) bool keeping at most ``limit`` uniformly chosen rows of every group (vectorized)."""
    n = len(groups)
    key = rng.random(n)
    codes, _ = pd.factorize(groups, sort=True)
    order = np.lexsort((key, codes))
    sorted_codes = codes[order]
    starts = np.r_[0, np.flatnonzero(np.diff(sorted_codes)) + 1]
    rank = np.arange(n) - np.repeat(starts, np.diff(np.r_[starts, n]))
    keep = np.zeros(n, bool)
    keep[order[rank < limit]] = True
    return keep


def sample_uniform(mask: np.ndarray, size: Optional[int], rng: np.random.Generator) -> np.ndarray:
    """(N,) bool keeping ``size`` uniformly chosen True entries of ``mask`` (all of them when size is
    None or larger; then ``rng`` is not drawn from, so a later draw of the same stream is unchanged)."""
    idx = np.flatnonzero(mask)
    if size is None or size >= len(idx):
        return np.asarray(mask, bool).copy()
    out = np.zeros(len(mask), bool)
    out[rng.choice(idx, size=size, replace=False)] = True
    return out


def apply_filter(table: pd.DataFrame, flt: ScenarioFilter, seed: int) -> pd.DataFrame:
    """Filter scenario rows (token, log_name, map_name, scenario_type, ...) as the devkit's builder.

    Returns one row per token, sorted by token.
    """
    mask = (
        _isin(table[SCENARIO_TYPE], flt.scenario_types)
        & _isin(table["map_name"], flt.map_names)
        & _isin(table["token"], flt.scenario_tokens)
        & _isin(table["log_name"], flt.log_names)
    )
    out = one_row_per_token(table.loc[mask])
    if flt.num_per_type is not None:
        rng = np.random.default_rng([seed, RNG_NUM_PER_TYPE])
        out = out.loc[sample_per_group(out[SCENARIO_TYPE].to_numpy(), flt.num_per_type, rng)]
    return out.reset_index(drop=True)
