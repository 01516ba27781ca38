"""Long-tail statistics of a scenario-type distribution (pure numpy, no I/O).

"Dominant" follows CAFE-AD's ``preprocess.py``: a type is dominant when its count is strictly
greater than the mean count per type, the mean taken over the types that occur (count > 0).
A type exactly at the mean is not dominant.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np


@dataclass(frozen=True)
class TypeCounts:
    """Counts per scenario type, sorted by count (descending) then name.

    Attributes:
        types: (K,) type names. counts: (K,) int64, every count > 0.
    """

    types: tuple[str, ...]
    counts: np.ndarray

    @property
    def total(self) -> int:
        return int(self.counts.sum())

    @property
    def shares(self) -> np.ndarray:
        """(K,) float64 fraction of the total per type (zeros when empty)."""
        return self.counts / self.total if self.total else np.zeros(len(self.counts))

    @property
    def mean(self) -> float:
        """Mean count per (occurring) type; 0.0 when empty."""
        return float(self.counts.mean()) if len(self.counts) else 0.0

    @property
    def dominant(self) -> np.ndarray:
        """(K,) bool, count strictly above the mean count per type."""
        return dominant_mask(self.counts)


def count_types(types: Iterable[str]) -> TypeCounts:
    """Count the occurrences of each type name (one entry per scenario row)."""
    arr = np.asarray(list(types) if not isinstance(types, np.ndarray) else types, dtype=object)
    if arr.size == 0:
        return TypeCounts((), np.zeros(0, np.int64))
    names, counts = np.unique(arr.astype(str), return_counts=True)
    order = np.lexsort((names, -counts))
    return TypeCounts(tuple(str(n) for n in names[order]), counts[order].astype(np.int64))


def dominant_mask(counts: np.ndarray) -> np.ndarray:
    """(K,) bool: counts strictly greater than their mean (CAFE-AD's above-average types)."""
    counts = np.asarray(counts, np.float64)
    if counts.size == 0:
        return np.zeros(0, bool)
    return counts > counts.mean()


def entropy_bits(counts: np.ndarray) -> float:
    """Shannon entropy (bits) of the distribution given by non-negative counts."""
    c = np.asarray(counts, np.float64)
    c = c[c > 0]
    if c.size == 0:
        return 0.0
    p = c / c.sum()
    return float(-(p * np.log2(p)).sum())


def gini(counts: np.ndarray) -> float:
    """Gini coefficient of the counts: 0 = uniform over types, towards 1 = one type holds all."""
    c = np.sort(np.asarray(counts, np.float64))
    n = c.size
    if n == 0 or c.sum() == 0:
        return 0.0
    rank = np.arange(1, n + 1)
    return float(2.0 * (rank * c).sum() / (n * c.sum()) - (n + 1) / n)


def static_share(tc: TypeCounts, static_types: Sequence[str]) -> float:
    """Fraction of all rows whose type is one of ``static_types``."""
    if tc.total == 0:
        return 0.0
    keep = np.isin(np.asarray(tc.types, dtype=object), list(static_types))
    return float(tc.counts[keep].sum() / tc.total)


def stats_report(
    tc: TypeCounts,
    static_types: Sequence[str],
    *,
    num_tokens: int,
    logs_read: int,
    skipped: Sequence[tuple[str, str]],
    scenarios_digest: str,
) -> dict:
    """The ``scenario_stats.json`` document (plain JSON types, stable key order when dumped sorted).

    Args:
        tc: counts over the scenario rows (one per token and type).
        num_tokens: distinct tagged tokens (a token with several types counts once here).
        skipped: (log file, reason) of every log that could not be read.
        scenarios_digest: ``scenario_digest`` of every row: two roots with the same digest hold
            the same tagged scenarios (logs.parquet has the digest of each log).
    """
    dom = tc.dominant
    return {
        "num_scenarios": tc.total,
        "num_tokens": int(num_tokens),
        "scenarios_digest": scenarios_digest,
        "num_types": len(tc.types),
        "counts": dict(zip(tc.types, (int(c) for c in tc.counts))),
        "shares": dict(zip(tc.types, (round(float(s), 8) for s in tc.shares))),
        "mean_count_per_type": tc.mean,
        "dominant_types": [t for t, d in zip(tc.types, dom) if d],
        "static_types": list(static_types),
        "static_share": static_share(tc, static_types),
        "entropy_bits": entropy_bits(tc.counts),
        "gini": gini(tc.counts),
        "logs_read": int(logs_read),
        "logs_skipped": len(skipped),
        "skipped_logs": [{"log": name, "reason": reason} for name, reason in skipped],
    }
