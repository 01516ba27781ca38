"""Bootstrap intervals per group of a table, for the figures that compare variants (notebooks)."""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from cafe_ad.analysis.bootstrap import keyed_rng, mean_ci
from cafe_ad.analysis.config import BootstrapConfig

INTERVAL_COLUMNS = ("estimate", "low", "high", "n")


def grouped_mean_ci(frame: pd.DataFrame, by: Sequence[str], value: str, cfg: BootstrapConfig) -> pd.DataFrame:
    """One row per group of ``by``: the group keys, then the mean of ``value`` with its percentile
    bootstrap interval (``INTERVAL_COLUMNS``; NaN values dropped). Each group draws from its own
    generator, from ``cfg.seed`` and its keys (``keyed_rng``): a rerun gives the same intervals, and
    a group's interval does not depend on the other groups."""
    by = list(by)
    rows = []
    for key, g in frame.groupby(by, sort=True):
        keys = key if isinstance(key, tuple) else (key,)
        rng = keyed_rng(cfg.seed, "mean", value, *keys)
        iv = mean_ci(g[value].to_numpy(np.float64), cfg.resamples, cfg.confidence, rng)
        rows.append({**dict(zip(by, keys)), **iv.as_dict()})
    return pd.DataFrame(rows, columns=[*by, *INTERVAL_COLUMNS])


def error_bars(table: pd.DataFrame) -> np.ndarray:
    """(2, N) distances below and above each estimate, as matplotlib's ``yerr`` takes them."""
    return np.abs(np.stack([table["estimate"] - table["low"], table["high"] - table["estimate"]]).astype(np.float64))
