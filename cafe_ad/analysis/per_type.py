"""Per-type Test14 scores: each challenge type's mean closed-loop score, per planner and split.

A type's score is the mean scenario score of its scenarios in the split (failed simulations as
the evaluate stage counts them), with the percentile-bootstrap interval over those scenarios.
Every challenge type gets a row, so a type the split lacks shows as ``n = 0`` (NaN estimate)
rather than disappearing; with ``n = 1`` the interval is that one scenario's score.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import pandas as pd

from cafe_ad.analysis.config import BootstrapConfig
from cafe_ad.analysis.intervals import INTERVAL_COLUMNS, grouped_mean_ci
from cafe_ad.analysis.long_tail import counted_scores
from cafe_ad.outputs import SCENARIO_TYPE
from cafe_ad.sim.metrics.aggregate import SCORE

KEYS = ["planner", "split", SCENARIO_TYPE]
COLUMNS = [*KEYS, *INTERVAL_COLUMNS]


def per_type_table(
    tables: Mapping[tuple[str, str], pd.DataFrame],
    types: Sequence[str],
    failed_as_zero: bool,
    cfg: BootstrapConfig,
) -> pd.DataFrame:
    """One row per (planner, split) of ``tables`` and type of ``types`` (COLUMNS; score x1).

    ``tables`` maps (planner label, split) to an evaluation table; rows keep its order (the
    intervals do not depend on it). Scenarios of other types are left out; a type without
    scenarios has n = 0 and NaN estimate and bounds.
    """
    frames = [
        counted_scores(t, failed_as_zero)
        .loc[lambda f: f[SCENARIO_TYPE].isin(types), [SCENARIO_TYPE, SCORE]]
        .assign(planner=planner, split=split)
        for (planner, split), t in tables.items()
    ]
    scores = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=[*KEYS, SCORE])
    ci = grouped_mean_ci(scores, KEYS, SCORE, cfg) if len(scores) else pd.DataFrame(columns=COLUMNS)
    grid = pd.DataFrame([(p, s, t) for (p, s) in tables for t in types], columns=KEYS)
    out = grid.merge(ci, on=KEYS, how="left")
    out["n"] = out["n"].fillna(0).astype("int64")
    return out[COLUMNS]


def absent_types(table: pd.DataFrame) -> dict[str, list[str]]:
    """{split: the types no planner has a scenario of} (in the table's type order)."""
    out = {}
    for split, g in table.groupby("split", sort=True):
        n = g.groupby(SCENARIO_TYPE, sort=False)["n"].max()
        out[str(split)] = [t for t in g[SCENARIO_TYPE].drop_duplicates() if n[t] == 0]
    return out
