"""Progress on stationary scenarios where the expert moves off (the paper's "stuck ego" case).

Scenarios: rows of an evaluation table whose type is one of the static types (``extract.
static_types``) and whose tagged frame the extract stage marks ``expert_moves`` (the expert
travels more than ``extract.descriptors.moving_threshold_m`` within the devkit's horizon). There
a planner that stays put loses ego_progress_along_expert_route and ego_is_making_progress.

Per planner and per type (and over all: 'all'): the mean of both metrics with a percentile
bootstrap interval; between two planners, the paired difference on the common scenarios.
Failed simulations have NaN metrics in the evaluation table and are left out (counted in n_failed).
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from cafe_ad.analysis.bootstrap import diff_ci, keyed_rng, mean_ci
from cafe_ad.analysis.config import BootstrapConfig
from cafe_ad.outputs import SCENARIO_TYPE

PROGRESS = "ego_progress_along_expert_route"
MAKING_PROGRESS = "ego_is_making_progress"
METRICS = (PROGRESS, MAKING_PROGRESS)
ALL_TYPES = "all"
COLUMNS = ["planner", SCENARIO_TYPE, "metric", "estimate", "low", "high", "n", "n_failed"]


def select_stationary(table: pd.DataFrame, scenarios: pd.DataFrame, static_types: Sequence[str]) -> pd.DataFrame:
    """Rows of ``table`` (an evaluation table) of static types whose expert moves off.

    ``scenarios``: extract-stage metadata with columns token, expert_moves (one value per frame).
    """
    moves = scenarios[["token", "expert_moves"]].drop_duplicates("token")
    sel = table[table[SCENARIO_TYPE].isin(list(static_types))].merge(moves, on="token", how="inner")
    return sel[sel["expert_moves"].fillna(False).astype(bool)].drop(columns="expert_moves").reset_index(drop=True)


def _groups(table: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    return [(ALL_TYPES, table)] + [(str(t), g) for t, g in table.groupby(SCENARIO_TYPE, sort=True)]


def progress_summary(tables: Mapping[str, pd.DataFrame], cfg: BootstrapConfig) -> pd.DataFrame:
    """Mean and interval of both metrics per planner label and type (COLUMNS)."""
    rows = []
    for label, table in sorted(tables.items()):
        for stype, g in _groups(table):
            failed = int((g["status"] != "ok").sum())
            for metric in METRICS:
                rng = keyed_rng(cfg.seed, "mean", label, stype, metric)
                ci = mean_ci(g[metric].to_numpy(np.float64), cfg.resamples, cfg.confidence, rng)
                rows.append([label, stype, metric, ci.estimate, ci.low, ci.high, ci.n, failed])
    return pd.DataFrame(rows, columns=COLUMNS)


def paired_difference(
    base: pd.DataFrame, other: pd.DataFrame, base_label: str, other_label: str, cfg: BootstrapConfig
) -> pd.DataFrame:
    """mean(other) - mean(base) on the scenarios both ran, per type and overall, paired by token."""
    both = base.merge(other, on=["token", SCENARIO_TYPE], suffixes=("_a", "_b"))
    rows = []
    for stype, g in _groups(both):
        for metric in METRICS:
            rng = keyed_rng(cfg.seed, "diff", base_label, other_label, stype, metric)
            ci = diff_ci(
                g[f"{metric}_a"].to_numpy(np.float64),
                g[f"{metric}_b"].to_numpy(np.float64),
                cfg.resamples,
                cfg.confidence,
                rng,
                paired=True,
            )
            failed = int(((g["status_a"] != "ok") | (g["status_b"] != "ok")).sum())
            rows.append([f"{other_label} - {base_label}", stype, metric, ci.estimate, ci.low, ci.high, ci.n, failed])
    return pd.DataFrame(rows, columns=COLUMNS)
