"""Closed-loop results: one row per (scenario, planner) with every metric, its validity and the score.

Columns: token, log_name, scenario_type, split, planner, observation, status ('ok'/'failed'),
traceback (None when ok), wall_s, score, then per metric ``<name>`` (score, NaN when unscored or
failed), ``<name>_valid`` and ``<name>.<statistic>`` for its named statistics.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from cafe_ad.nuplan.vehicle import PACIFICA, VehicleParameters
from cafe_ad.outputs import SCENARIO_TYPE
from cafe_ad.sim.history import SimulationHistory
from cafe_ad.sim.metrics import MetricsConfig, compute_metrics, metric_names
from cafe_ad.sim.metrics.adapters import trace_from_history
from cafe_ad.sim.metrics.aggregate import SCORE, scenario_score, summarize

ID_COLUMNS = ("token", "log_name", SCENARIO_TYPE, "split", "planner", "observation", "status", "traceback", "wall_s")


class MetricsEvaluator:
    """``on_history`` for the runner: history -> {column: value} of every metric and the score.

    Runs inside the simulation worker, so only the small dict travels back.
    """

    def __init__(self, cfg: MetricsConfig, vehicle: VehicleParameters = PACIFICA, open_loop: bool = False):
        """``open_loop``: the score is the OLS (``cfg.open_loop``'s aggregation), else the CLS."""
        self.cfg, self.vehicle = cfg, vehicle
        self.aggregation = cfg.open_loop if open_loop else cfg

    def __call__(self, history: SimulationHistory) -> dict[str, float]:
        values = compute_metrics(trace_from_history(history, self.vehicle), history.map_api, self.cfg)
        row: dict[str, float] = {}
        for name, v in values.items():
            row[name] = np.nan if v.score is None else float(v.score)
            row[f"{name}_valid"] = bool(v.valid)
            row.update({f"{name}.{k}": float(x) for k, x in sorted(v.details.items())})
        row[SCORE] = scenario_score({n: row[n] for n in values if values[n].score is not None}, self.aggregation)
        return row


def scored_metric_names() -> list[str]:
    from cafe_ad.sim.metrics import get_metric

    return [n for n in metric_names() if get_metric(n).scored]


def scored_metric_names_by_observation(cfg: MetricsConfig) -> dict[str, list[str]]:
    """Observation model -> the scored metrics its score aggregates, in registry order: the CLS
    metrics for closed-loop runs, the open-loop ones for 'open_loop' (each run computes both)."""
    from cafe_ad.sim.log_playback import OPEN_LOOP
    from cafe_ad.sim.observations import IDMObservation, LogObservation

    def names(aggregation) -> list[str]:
        used = set(aggregation.multipliers) | set(aggregation.weights)
        return [n for n in scored_metric_names() if n in used]

    closed = names(cfg)
    return {LogObservation.kind: closed, IDMObservation.kind: closed, OPEN_LOOP: names(cfg.open_loop)}


def results_table(
    results: Sequence, log_names: Sequence[str], planner: str, observation: str, split: str
) -> pd.DataFrame:
    """The results table of runner ``SimulationResult``s (``output`` = MetricsEvaluator rows)."""
    rows = []
    for res, log_name in zip(results, log_names):
        row = {
            "token": res.ref.token,
            "log_name": log_name,
            SCENARIO_TYPE: res.ref.scenario_type,
            "split": split,
            "planner": planner,
            "observation": observation,
            "status": res.status,
            "traceback": res.error,
            "wall_s": float(res.wall_s),
        }
        row.update(res.output or {})
        rows.append(row)
    table = pd.DataFrame(rows, columns=list(ID_COLUMNS)) if not rows else pd.DataFrame(rows)
    for name in metric_names():  # failed-only tables still carry every metric column
        for col, fill in ((name, np.nan), (f"{name}_valid", False)):
            if col not in table:
                table[col] = fill
    if SCORE not in table:
        table[SCORE] = np.nan
    first = [c for c in ID_COLUMNS] + [SCORE]
    # a token tagged with several types is one scenario per type (nuPlan's scenario builder)
    return (
        table[first + sorted(c for c in table.columns if c not in first)]
        .sort_values([SCENARIO_TYPE, "token"], kind="stable")
        .reset_index(drop=True)
    )


def metrics_document(table: pd.DataFrame, cfg: MetricsConfig, failed_as_zero: bool) -> dict:
    """CLS over the table (failed scenarios scored 0 or left out), with counts of failures
    (NaN where nothing is averaged; ``json_safe`` before writing)."""
    failed = table["status"] != "ok"
    counted = table.copy()
    names = scored_metric_names()
    if failed_as_zero:
        counted.loc[failed, [SCORE, *names]] = 0.0
    else:
        counted = counted[~failed]
    doc = summarize(counted, cfg, names)
    doc["num_failed"] = int(failed.sum())
    doc["failed_as_zero"] = bool(failed_as_zero)
    doc["failed_tokens"] = sorted(table.loc[failed, "token"].astype(str).unique().tolist())
    return doc


def json_safe(obj):
    """NaN (an empty split, a metric no scenario scored) -> None, so the document is valid JSON."""
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, float) and np.isnan(obj):
        return None
    return obj
