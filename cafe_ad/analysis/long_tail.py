"""Long tail vs score: each type's closed-loop score against its training frequency, per variant.

The per-type score is the mean scenario score of the type (failed simulations as the evaluate
stage counts them: 0 with ``failed_as_zero``, else left out). A type is dominant when the split
stage's mask says so (train count above the mean per type). The summary number of a variant is
the gap = mean over dominant types of the per-type score - mean over rare types; CAFE-AD's claim
is that its gap is smaller than PLUTO's.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np
import pandas as pd

from cafe_ad.outputs import SCENARIO_TYPE
from cafe_ad.sim.metrics.aggregate import SCORE

COLUMNS = ["variant", SCENARIO_TYPE, "score", "num_scenarios", "train_count", "train_share", "dominant"]


def counted_scores(table: pd.DataFrame, failed_as_zero: bool) -> pd.DataFrame:
    """The evaluation table's rows as the score counts them: failed ones scored 0 or left out."""
    t = table.copy()
    failed = t["status"] != "ok"
    if failed_as_zero:
        t.loc[failed, SCORE] = 0.0
    else:
        t = t[~failed]
    return t


def per_type_scores(table: pd.DataFrame, failed_as_zero: bool) -> pd.DataFrame:
    """scenario_type, score (mean), num_scenarios of one evaluation table."""
    g = counted_scores(table, failed_as_zero).groupby(SCENARIO_TYPE, sort=True)[SCORE]
    return pd.DataFrame({"score": g.mean(), "num_scenarios": g.size()}).reset_index()


def long_tail_table(
    tables: Mapping[str, pd.DataFrame],
    train_counts: Mapping[str, int],
    dominant_types: set[str] | list[str],
    failed_as_zero: bool,
) -> pd.DataFrame:
    """One row per (variant, type) with the type's training count and share (COLUMNS)."""
    total = float(sum(train_counts.values()))
    dominant = set(dominant_types)
    frames = []
    for variant, table in sorted(tables.items()):
        s = per_type_scores(table, failed_as_zero)
        counts = s[SCENARIO_TYPE].map(lambda t: int(train_counts.get(t, 0)))
        frames.append(
            s.assign(
                variant=variant,
                train_count=counts,
                train_share=counts / total if total else np.nan,
                dominant=s[SCENARIO_TYPE].isin(dominant),
            )
        )
    if not frames:
        return pd.DataFrame(columns=COLUMNS)
    return pd.concat(frames, ignore_index=True)[COLUMNS]


def score_gaps(table: pd.DataFrame) -> dict[str, dict[str, float]]:
    """{variant: {dominant, rare, gap, num_dominant_types, num_rare_types}} (NaN when a side is empty)."""
    out = {}
    for variant, g in table.groupby("variant", sort=True):
        dom = g.loc[g["dominant"], "score"]
        rare = g.loc[~g["dominant"], "score"]
        d = float(dom.mean()) if len(dom) else float("nan")
        r = float(rare.mean()) if len(rare) else float("nan")
        out[str(variant)] = {
            "dominant": d,
            "rare": r,
            "gap": d - r,
            "num_dominant_types": int(len(dom)),
            "num_rare_types": int(len(rare)),
        }
    return out


def gap_change(gaps: Mapping[str, Mapping[str, float]], base: str, other: str) -> float:
    """gap(other) - gap(base); negative when ``other`` narrows the gap. NaN if either is missing."""
    if base not in gaps or other not in gaps:
        return float("nan")
    return float(gaps[other]["gap"] - gaps[base]["gap"])
