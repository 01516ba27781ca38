"""The browser's index: one row per evaluated (planner, split, observation model, scenario), and
which scenarios get a page.

A scenario page is keyed by (observation, token, scenario_type): the simulation of a planner does
not depend on the split (the evaluate stage simulates a scenario once per observation model), so
every split's row of a scenario links to the same page, which holds all its planners.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping, Optional, Sequence

import numpy as np
import pandas as pd

from cafe_ad.outputs import SCENARIO_TYPE
from cafe_ad.sim.metrics.aggregate import SCORE

STATUS_OK = "ok"  # cafe_ad.sim.runner.STATUS_OK: the results tables' status of a scored run
INDEX_COLUMNS = ("planner", "split", "observation", SCENARIO_TYPE, "token", "log_name", "status", SCORE)
PAGES_DIR = "scenarios"


@dataclass(frozen=True, order=True)
class PageKey:
    """One scenario page: the scenario under one observation model."""

    observation: str
    token: str
    scenario_type: str

    @property
    def relative_path(self) -> str:
        """The page's path relative to the site root (forward slashes: it is also the link)."""
        return f"{PAGES_DIR}/{self.observation}/{self.token}_{self.scenario_type}.html"


def read_results(eval_dir: Path) -> pd.DataFrame:
    """Every results table under ``eval_dir`` concatenated (empty, with the index columns, if none)."""
    tables = [pd.read_parquet(p) for p in sorted(Path(eval_dir).glob("*.parquet"))]
    tables = [t for t in tables if len(t)]
    if not tables:
        return pd.DataFrame(columns=list(INDEX_COLUMNS))
    return pd.concat(tables, ignore_index=True)


def page_key(row) -> PageKey:
    return PageKey(str(row.observation), str(row.token), str(row.scenario_type))


def failing_metrics(results: pd.DataFrame, metrics: Sequence[str], fail_below: float) -> list[list[str]]:
    """Per row, the scored metrics whose score is below ``fail_below`` (unscored ones are not listed)."""
    if not len(results):
        return []
    present = [m for m in metrics if m in results.columns]
    scores = results[present].to_numpy(np.float64) if present else np.zeros((len(results), 0))
    below = np.nan_to_num(scores, nan=np.inf) < fail_below
    return [[present[j] for j in np.flatnonzero(r)] for r in below]


def select_pages(results: pd.DataFrame, available: Iterable[PageKey], max_pages: int) -> list[PageKey]:
    """Up to ``max_pages`` of the ``available`` pages, worst first and one scenario type at a time.

    A page's badness is the lowest CLS any planner scored on it (a failed run counts 0), so the
    pages show where planners break; taking types in turn keeps rare types in the capped set.
    """
    available = set(available)
    if not available or max_pages <= 0:
        return []
    keyed = results.assign(_key=[page_key(r) for r in results.itertuples()])
    keyed = keyed[keyed["_key"].isin(available)]
    worst = keyed.assign(_s=keyed[SCORE].astype(float).fillna(0.0)).groupby("_key")["_s"].min()
    by_type: dict[str, list[PageKey]] = {}
    for key in sorted(available, key=lambda k: (worst.get(k, 0.0), k)):
        by_type.setdefault(key.scenario_type, []).append(key)
    order = sorted(by_type, key=lambda t: (worst.get(by_type[t][0], 0.0), t))
    chosen: list[PageKey] = []
    while len(chosen) < max_pages and any(by_type[t] for t in order):
        for t in order:
            if by_type[t] and len(chosen) < max_pages:
                chosen.append(by_type[t].pop(0))
    return chosen


def index_rows(
    results: pd.DataFrame, metrics: Mapping[str, Sequence[str]], fail_below: float, pages: Iterable[PageKey]
) -> list[dict]:
    """The index table as JSON records: the index columns, the failing metrics (of those that the
    row's observation model scores: ``metrics[observation]``) and the page link (None where the
    scenario has no page). Sorted by planner, split, observation, type, token."""
    pages = set(pages)
    table = results.sort_values(["planner", "split", "observation", SCENARIO_TYPE, "token"], kind="stable").reset_index(
        drop=True
    )
    failing: list[list[str]] = [[] for _ in range(len(table))]
    for observation, group in table.groupby("observation", sort=False):
        for i, fails in zip(group.index, failing_metrics(group, metrics.get(str(observation), ()), fail_below)):
            failing[i] = fails
    rows = []
    for row, fails in zip(table.itertuples(index=False), failing):
        key = page_key(row)
        score = getattr(row, SCORE)
        rows.append(
            {
                "planner": row.planner,
                "split": row.split,
                "observation": row.observation,
                SCENARIO_TYPE: row.scenario_type,
                "token": row.token,
                "log_name": row.log_name,
                "status": row.status,
                "score": None if pd.isna(score) else round(float(score), 4),
                "failing": fails,
                "page": key.relative_path if key in pages else None,
            }
        )
    return rows


def metric_breakdown(results: pd.DataFrame, key: PageKey, metrics: Sequence[str]) -> dict[str, dict]:
    """planner -> {"status", "score", "metrics": [score or None per metric]} for one page's scenario
    (the first split's row: every split holds the same simulation); ``metrics``: those the page's
    observation model scores."""
    sel = results[
        (results["observation"] == key.observation)
        & (results["token"] == key.token)
        & (results[SCENARIO_TYPE] == key.scenario_type)
    ].drop_duplicates("planner")
    out = {}
    for row in sel.to_dict("records"):  # records: metric columns need not be identifiers
        out[str(row["planner"])] = {
            "status": row["status"],
            "score": _opt(row.get(SCORE)),
            "metrics": [_opt(row.get(m)) for m in metrics],
        }
    return out


def _opt(value) -> Optional[float]:
    return None if value is None or pd.isna(value) else round(float(value), 4)
