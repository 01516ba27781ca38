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

from cafe_ad.analysis.bootstrap import diff_ci, mean_ci
from cafe_ad.analysis.config import BootstrapConfig
from cafe_ad.analysis.long_tail import counted_scores
from cafe_ad.analysis.tables import PERCENT, run_stem
from cafe_ad.outputs import TOKEN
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


def _scores(table: pd.DataFrame, failed_as_zero: bool) -> pd.Series:
    return counted_scores(table, failed_as_zero).set_index(TOKEN)[SCORE]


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
    rng = np.random.default_rng(cfg.seed)
    rows = []
    for split in splits:
        for obs in observations:
            for label, planner in planners:
                table = tables.get(run_stem(planner, obs, split))
                if table is None:
                    continue
                iv = mean_ci(_scores(table, failed_as_zero).to_numpy(np.float64), cfg.resamples, cfg.confidence, rng)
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
    rng = np.random.default_rng(cfg.seed)
    rows = []
    for split in splits:
        for obs in observations:
            for base, comp in pairs:
                a, b = tables.get(run_stem(base, obs, split)), tables.get(run_stem(comp, obs, split))
                if a is None or b is None:
                    continue
                both = pd.concat([_scores(a, failed_as_zero), _scores(b, failed_as_zero)], axis=1, join="inner")
                sa, sb = both.iloc[:, 0].to_numpy(np.float64), both.iloc[:, 1].to_numpy(np.float64)
                d = diff_ci(sa, sb, cfg.resamples, cfg.confidence, rng, paired=True)
                outside = d.n > 0 and (d.low > 0.0 or d.high < 0.0)
                rows.append(
                    [base, comp, split, obs, PERCENT * sa.mean(), PERCENT * sb.mean()]
                    + [PERCENT * v for v in (d.estimate, d.low, d.high)]
                    + [d.n, OUTSIDE if outside else INSIDE]
                )
    return pd.DataFrame(rows, columns=DIFF_COLUMNS)
