"""The CLS score: per scenario and over scenarios (nuplan-devkit ``weighted_average_metric_aggregator``).

- scenario score = prod(multiplier metrics) * sum(w_k s_k) / sum(w_k)  (weights 5/5/4/2 -> 16);
- final score = plain mean over scenarios (= sum_type mean_type * n_type / sum n_type), not the
  mean of the per-type means; per-type means are reported beside it.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np
import pandas as pd

from cafe_ad.outputs import SCENARIO_TYPE
from cafe_ad.sim.metrics.config import MetricsConfig
from cafe_ad.sim.metrics.registry import get_metric

SCORE = "score"
SCENARIO_TYPE = SCENARIO_TYPE


def check_aggregation(cfg: MetricsConfig) -> None:
    """Every multiplier / weighted metric must be registered and scored (fails loudly)."""
    for name in (*cfg.multipliers, *cfg.weights):
        if not get_metric(name).scored:
            raise ValueError(f"metric {name!r} is unscored and cannot enter the CLS score")


def scenario_score(scores: Mapping[str, float], cfg: MetricsConfig) -> float:
    """One scenario's score from its metric scores {name: score}."""
    check_aggregation(cfg)
    mult = float(np.prod([scores[m] for m in cfg.multipliers]))
    w = np.array(list(cfg.weights.values()), dtype=np.float64)
    s = np.array([scores[m] for m in cfg.weights], dtype=np.float64)
    return mult * float(w @ s / w.sum())


def score_column(table: pd.DataFrame, cfg: MetricsConfig) -> np.ndarray:
    """(S,) scenario scores of a results table with one column per metric."""
    check_aggregation(cfg)
    mult = table[list(cfg.multipliers)].to_numpy(np.float64).prod(axis=1)
    w = np.array(list(cfg.weights.values()), dtype=np.float64)
    return mult * (table[list(cfg.weights)].to_numpy(np.float64) @ w) / w.sum()


def summarize(table: pd.DataFrame, cfg: MetricsConfig, metric_columns: list[str]) -> dict:
    """The metrics document of one results table (scores in [0, 1]; papers print x100).

    ``table`` holds the scenarios to count (failed ones already scored as the caller decides),
    with columns ``score``, ``scenario_type`` and every name in ``metric_columns``.
    """
    by_type = table.groupby(SCENARIO_TYPE, sort=True)
    return {
        "score": float(table[SCORE].mean()) if len(table) else float("nan"),
        "num_scenarios": int(len(table)),
        "mean_of_type_means": float(by_type[SCORE].mean().mean()) if len(table) else float("nan"),
        "metrics": {m: float(table[m].mean()) for m in metric_columns},
        "per_type": {
            str(t): {
                "score": float(g[SCORE].mean()),
                "num_scenarios": int(len(g)),
                "metrics": {m: float(g[m].mean()) for m in metric_columns},
            }
            for t, g in by_type
        },
    }
