"""The training-split strategies: pure functions from a candidate pool to the chosen rows.

The pool is one row per token (the split's rows of the train logs before its size sample),
labelled as the split labels it: the devkit's MAX(type) over the token's allowed tags. That
label is the one the model is trained with (type id, dominant mask), so the multi-tag rule of
every strategy is: **a token counts once, under its split label**. Each function returns a
(N,) bool mask of the pool; all randomness comes from the generator passed in.

- ``uniform``: ``size`` rows uniformly (the split's own train sample is this law).
- ``type_cap``: at most ``cap`` rows per label (uniformly within it), then uniform to ``size``.
- ``balanced``: per-label counts proportional to count ** (1 - alpha), water-filled so no label
  gets more rows than it has (the surplus goes to the others), rounded by largest remainder,
  then uniform within each label. alpha = 0: proportional allocation (every row's chance is
  size / N, the uniform law); alpha = 1: equal counts per label while the labels have them.
- ``dedup``: near-duplicates removed (``near_duplicates``), then uniform to ``size``.
- ``hard``: weighted sampling without replacement (Efraimidis-Spirakis keys), a hard row
  (proxy score below the threshold) weighing ``weight``, every other row 1.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from cafe_ad.constants import US_PER_S
from cafe_ad.curation.config import DedupConfig, HardConfig
from cafe_ad.outputs import SCENARIO_TYPE
from cafe_ad.scenarios.filter import sample_per_group, sample_uniform

AGENT_COUNT_COLUMNS = ("num_vehicles", "num_pedestrians", "num_cyclists")


def uniform(pool: pd.DataFrame, size: int | None, rng: np.random.Generator) -> np.ndarray:
    return sample_uniform(np.ones(len(pool), bool), size, rng)


def type_cap(pool: pd.DataFrame, size: int | None, cap: int, rng: np.random.Generator) -> np.ndarray:
    capped = sample_per_group(pool[SCENARIO_TYPE].to_numpy(dtype=object).astype(str), cap, rng)
    return sample_uniform(capped, size, rng)


def balanced_quotas(counts: np.ndarray, size: int, alpha: float) -> np.ndarray:
    """(K,) int64 rows per label: shares proportional to counts ** (1 - alpha), none above its count.

    Labels whose ideal share reaches their count are filled whole and the rest is shared anew
    among the others (water-filling); the integer counts are the floors plus one row each for
    the largest remainders (ties: the earlier label).
    """
    counts = np.asarray(counts, np.int64)
    size = int(min(size, counts.sum()))
    fixed = np.zeros(len(counts), bool)
    while True:
        free = np.flatnonzero(~fixed)
        if not len(free):
            return counts.copy()
        rest = size - int(counts[fixed].sum())
        weight = counts[free].astype(np.float64) ** (1.0 - alpha)
        ideal = rest * weight / weight.sum()
        full = ideal >= counts[free]
        if not full.any():
            break
        fixed[free[full]] = True
    quota = counts.copy()
    quota[free] = np.floor(ideal).astype(np.int64)
    short = rest - int(quota[free].sum())
    order = np.argsort(-(ideal - np.floor(ideal)), kind="stable")[:short]
    quota[free[order]] += 1
    return quota


def balanced(pool: pd.DataFrame, size: int | None, alpha: float, rng: np.random.Generator) -> np.ndarray:
    labels = pool[SCENARIO_TYPE].to_numpy(dtype=object).astype(str)
    names, codes, counts = np.unique(labels, return_inverse=True, return_counts=True)
    quota = balanced_quotas(counts, len(pool) if size is None else size, alpha)
    out = np.zeros(len(pool), bool)
    for k in range(len(names)):
        rows = np.flatnonzero(codes == k)
        out[rng.choice(rows, size=int(quota[k]), replace=False)] = True
    return out


def near_duplicates(pool: pd.DataFrame, cfg: DedupConfig) -> np.ndarray:
    """(N,) bool, True for a row that nearly repeats a KEPT row of its log at most ``window_s``
    earlier: the same label, the expert's displacement, the ego speed and the agent count within
    their tolerances. Rows are visited in time order per log, and a row compares only with kept
    rows, so a long stationary episode keeps one row per ``window_s``."""
    log = pool["log_name"].to_numpy(dtype=object).astype(str)
    t = pool["timestamp_us"].to_numpy(np.int64)
    label = pool[SCENARIO_TYPE].to_numpy(dtype=object).astype(str)
    disp = pool["future_displacement_m"].to_numpy(np.float64)
    speed = pool["ego_speed_mps"].to_numpy(np.float64)
    agents = pool[list(AGENT_COUNT_COLUMNS)].to_numpy(np.int64).sum(axis=1)
    window_us = cfg.window_s * US_PER_S
    dup = np.zeros(len(pool), bool)
    order = np.lexsort((t, log))
    kept: list[int] = []  # kept rows of the current log within the window, oldest first
    for pos, i in enumerate(order):
        if pos and log[i] != log[order[pos - 1]]:
            kept = []
        kept = [k for k in kept if t[i] - t[k] <= window_us]
        if any(
            label[k] == label[i]
            and abs(disp[k] - disp[i]) <= cfg.max_displacement_diff_m
            and abs(speed[k] - speed[i]) <= cfg.max_speed_diff_mps
            and abs(agents[k] - agents[i]) <= cfg.max_agent_count_diff
            for k in kept
        ):
            dup[i] = True
        else:
            kept.append(i)
    return dup


def dedup(pool: pd.DataFrame, size: int | None, cfg: DedupConfig, rng: np.random.Generator) -> np.ndarray:
    return sample_uniform(~near_duplicates(pool, cfg), size, rng)


def hard(
    pool: pd.DataFrame, size: int | None, proxy_score: np.ndarray, cfg: HardConfig, rng: np.random.Generator
) -> np.ndarray:
    """``proxy_score``: (N,) float, NaN where the proxy was not computed (weight 1)."""
    score = np.asarray(proxy_score, np.float64)
    weight = np.where(np.nan_to_num(score, nan=np.inf) < cfg.hard_below, cfg.weight, 1.0)
    if size is None or size >= len(pool):
        return np.ones(len(pool), bool)
    keys = np.log(rng.random(len(pool))) / weight  # Efraimidis-Spirakis: the largest keys win
    out = np.zeros(len(pool), bool)
    out[np.argsort(-keys, kind="stable")[:size]] = True
    return out
