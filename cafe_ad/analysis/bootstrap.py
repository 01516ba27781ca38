"""Percentile bootstrap confidence intervals of a mean and of a difference of means (pure numpy).

All resamples are drawn at once as an (R, n) index matrix, so there is no per-resample Python
loop. The generator is passed in: the same seed gives the same interval, bit for bit.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from typing import Hashable, Optional

import numpy as np


@dataclass(frozen=True)
class Interval:
    """A point estimate with its two-sided percentile interval.

    Attributes:
        estimate: the statistic on the full sample (NaN for an empty sample).
        low, high: the (1 - confidence) / 2 and (1 + confidence) / 2 percentiles of the
            bootstrap distribution (NaN for an empty sample).
        n: sample size (pairs for a paired difference).
    """

    estimate: float
    low: float
    high: float
    n: int

    def as_dict(self, prefix: str = "") -> dict[str, float]:
        return {
            f"{prefix}estimate": self.estimate,
            f"{prefix}low": self.low,
            f"{prefix}high": self.high,
            f"{prefix}n": self.n,
        }


_EMPTY = Interval(float("nan"), float("nan"), float("nan"), 0)


def keyed_rng(seed: int, *key: Hashable) -> np.random.Generator:
    """The generator of one interval: from the seed and the interval's own key (its run, group,
    statistic), so an interval is the same whichever other rows its table holds and in whatever
    order (one stream shared by a table's rows moved every later row's interval when a run was
    added). Key parts count by their ``str``."""
    return np.random.default_rng([int(seed), *(zlib.crc32(str(k).encode()) for k in key)])


def _percentiles(stats: np.ndarray, confidence: float) -> tuple[float, float]:
    alpha = (1.0 - confidence) / 2.0
    lo, hi = np.quantile(stats, [alpha, 1.0 - alpha])
    return float(lo), float(hi)


def resample_means(values: np.ndarray, resamples: int, rng: np.random.Generator) -> np.ndarray:
    """(R,) means of R resamples with replacement of ``values`` (n,)."""
    v = np.asarray(values, np.float64)
    idx = rng.integers(0, len(v), size=(resamples, len(v)))
    return v[idx].mean(axis=1)


def mean_ci(values: np.ndarray, resamples: int, confidence: float, rng: np.random.Generator) -> Interval:
    """Percentile bootstrap interval of the mean of ``values`` (NaNs are dropped first)."""
    v = np.asarray(values, np.float64)
    v = v[~np.isnan(v)]
    if len(v) == 0:
        return _EMPTY
    lo, hi = _percentiles(resample_means(v, resamples, rng), confidence)
    return Interval(float(v.mean()), lo, hi, int(len(v)))


def diff_ci(
    a: np.ndarray,
    b: np.ndarray,
    resamples: int,
    confidence: float,
    rng: np.random.Generator,
    paired: Optional[bool] = None,
) -> Interval:
    """Interval of mean(b) - mean(a).

    ``paired``: resample pairs (a_i, b_i) together (same scenarios under two planners); needs
    equal lengths. None: paired when the lengths agree. Unpaired resamples each independently.
    A NaN in either member of a pair drops the pair; unpaired NaNs are dropped per sample.
    """
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    if paired is None:
        paired = len(a) == len(b)
    if paired:
        if len(a) != len(b):
            raise ValueError(f"paired bootstrap needs equal lengths, got {len(a)} and {len(b)}")
        keep = ~(np.isnan(a) | np.isnan(b))
        d = b[keep] - a[keep]
        return mean_ci(d, resamples, confidence, rng)
    a, b = a[~np.isnan(a)], b[~np.isnan(b)]
    if len(a) == 0 or len(b) == 0:
        return _EMPTY
    stats = resample_means(b, resamples, rng) - resample_means(a, resamples, rng)
    lo, hi = _percentiles(stats, confidence)
    return Interval(float(b.mean() - a.mean()), lo, hi, int(min(len(a), len(b))))
