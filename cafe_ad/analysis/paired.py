"""Intervals over scenarios for the report's scores, and paired differences between planners.

A planner's CLS-NR / CLS-R on a split is the mean of its scenario scores (failed simulations as
the evaluate stage counts them), so its interval is the percentile bootstrap of that mean over
the scenarios. Two planners run on the same scenarios, so their difference is bootstrapped over
the pairs (one resample draws the same scenarios for both). What an interval can say is limited
to the scenarios: it is the noise of the test set for one training run, not the spread over
training seeds (``make bench-seeds`` measures that).
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from cafe_ad.analysis.bootstrap import diff_ci, keyed_rng, mean_ci
from cafe_ad.analysis.config import BootstrapConfig
from cafe_ad.analysis.long_tail import counted_scores
from cafe_ad.analysis.tables import PERCENT, run_stem
from cafe_ad.outputs import SCENARIO_KEY
from cafe_ad.sim.metrics.aggregate import SCORE

SCORE_COLUMNS = ["planner", "split", "observation", "estimate", "low", "high", "n"]
DIFF_COLUMNS = [
    "baseline",
    "compared",
    "split",
    "observation",
    "baseline_score",
    "compared_score",
    "difference",
    "low",
    "high",
    "n",
    "reading",
]
OUTSIDE, INSIDE = "interval excludes 0", "interval holds 0"


def keyed_scores(table: pd.DataFrame, failed_as_zero: bool) -> pd.Series:
    """Scores keyed by scenario: a token is in a mined split once per challenge type it is tagged
    with (``mine.all_tags``), so the token alone does not pair two planners' rows."""
    return counted_scores(table, failed_as_zero).set_index(list(SCENARIO_KEY))[SCORE]


def score_intervals(
    tables: Mapping[str, pd.DataFrame],
    planners: Sequence[tuple[str, str]],
    splits: Sequence[str],
    observations: Sequence[str],
    failed_as_zero: bool,
    cfg: BootstrapConfig,
) -> pd.DataFrame:
    """One row per (planner label, split, observation) whose run exists: its score x100 with the
    interval over scenarios (SCORE_COLUMNS). ``planners``: (label, evaluate planner name)."""
    rows = []
    for split in splits:
        for obs in observations:
            for label, planner in planners:
                table = tables.get(run_stem(planner, obs, split))
                if table is None:
                    continue
                rng = keyed_rng(cfg.seed, "mean", planner, split, obs)
                iv = mean_ci(
                    keyed_scores(table, failed_as_zero).to_numpy(np.float64), cfg.resamples, cfg.confidence, rng
                )
                rows.append([label, split, obs, *(PERCENT * v for v in (iv.estimate, iv.low, iv.high)), iv.n])
    return pd.DataFrame(rows, columns=SCORE_COLUMNS)


def paired_differences(
    tables: Mapping[str, pd.DataFrame],
    pairs: Sequence[tuple[str, str]],
    splits: Sequence[str],
    observations: Sequence[str],
    failed_as_zero: bool,
    cfg: BootstrapConfig,
) -> pd.DataFrame:
    """compared - baseline (x100) over the scenarios both ran, bootstrapped over the pairs
    (DIFF_COLUMNS); ``reading`` says whether the interval excludes 0. ``pairs`` are evaluate
    planner names (baseline, compared); a pair with a missing run is left out."""
    rows = []
    for split in splits:
        for obs in observations:
            for base, comp in pairs:
                a, b = tables.get(run_stem(base, obs, split)), tables.get(run_stem(comp, obs, split))
                if a is None or b is None:
                    continue
                both = pd.concat(
                    [keyed_scores(a, failed_as_zero), keyed_scores(b, failed_as_zero)], axis=1, join="inner"
                )
                rng = keyed_rng(cfg.seed, "diff", base, comp, split, obs)
                rows.append([base, comp, split, obs, *paired_row(both.iloc[:, 0], both.iloc[:, 1], cfg, rng)])
    return pd.DataFrame(rows, columns=DIFF_COLUMNS)


SEED_COLUMNS = ["seed", "baseline_score", "compared_score", "difference", "low", "high", "n", "reading"]
SEED_MEAN = "mean over seeds"  # the ``seed`` of the row whose scenario scores are seed-averaged


def seed_differences(
    runs: Mapping[int, tuple[pd.DataFrame, pd.DataFrame]],
    failed_as_zero: bool,
    cfg: BootstrapConfig,
) -> pd.DataFrame:
    """compared - baseline (x100) per training seed and over the seeds (SEED_COLUMNS).

    ``runs``: seed -> (baseline's table, compared's table), one split and observation. A seed's
    row is the paired bootstrap over the scenarios both ran with that seed. The last row
    (``seed`` = SEED_MEAN) averages each scenario's score over the seeds first (the scenarios
    every seed ran) and bootstraps that paired difference over the scenarios: its interval
    holds the test set's noise with the seed noise averaged in, not a spread over seeds (the
    per-seed rows show that)."""
    rows, base_cols, comp_cols = [], [], []
    for seed, (a, b) in sorted(runs.items()):
        both = pd.concat([keyed_scores(a, failed_as_zero), keyed_scores(b, failed_as_zero)], axis=1, join="inner")
        base_cols.append(both.iloc[:, 0].rename(seed))
        comp_cols.append(both.iloc[:, 1].rename(seed))
        rows.append([seed, *paired_row(both.iloc[:, 0], both.iloc[:, 1], cfg, keyed_rng(cfg.seed, "seed", seed))])
    if rows:
        base = pd.concat(base_cols, axis=1, join="inner").mean(axis=1)
        comp = pd.concat(comp_cols, axis=1, join="inner").mean(axis=1)
        rng = keyed_rng(cfg.seed, "seed", SEED_MEAN)
        rows.append([SEED_MEAN, *paired_row(base, comp.reindex(base.index), cfg, rng)])
    return pd.DataFrame(rows, columns=SEED_COLUMNS)


def paired_row(base: pd.Series, comp: pd.Series, cfg: BootstrapConfig, rng: np.random.Generator) -> list:
    """[base x100, comp x100, comp - base x100, low, high, n, reading] over aligned scenarios."""
    sa, sb = base.to_numpy(np.float64), comp.to_numpy(np.float64)
    d = diff_ci(sa, sb, cfg.resamples, cfg.confidence, rng, paired=True)
    outside = d.n > 0 and (d.low > 0.0 or d.high < 0.0)
    return [PERCENT * sa.mean(), PERCENT * sb.mean(), *(PERCENT * v for v in (d.estimate, d.low, d.high)), d.n] + [
        OUTSIDE if outside else INSIDE
    ]
