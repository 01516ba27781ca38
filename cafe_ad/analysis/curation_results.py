"""What each curation strategy does in closed loop: scores per strategy over all, dominant and
rare test scenarios, the paired difference to ``uniform``, and the score per type.

Inputs are the curated planners' evaluation tables (``cafe_ad/curation/runs.py``: one evaluate
root per strategy and planner). A test scenario is *dominant* when its (mined) type is dominant
in the split stage's mask (the uncurated training split's above-mean rule), *rare* otherwise:
one fixed grouping, so every strategy is scored on the same scenarios of each group, whatever
its own mask. Intervals are percentile bootstraps over the scenarios (``analysis/paired.py``);
they hold the test set's noise for one training run, not the spread over training seeds.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from cafe_ad import outputs
from cafe_ad.analysis.bootstrap import keyed_rng, mean_ci
from cafe_ad.analysis.config import BootstrapConfig
from cafe_ad.analysis.paired import DIFF_COLUMNS, keyed_scores, paired_row
from cafe_ad.analysis.scenario_scores import eval_tables
from cafe_ad.analysis.tables import PERCENT, run_stem
from cafe_ad.curation.config import CurateRunsConfig
from cafe_ad.curation.runs import EVAL_DIR
from cafe_ad.outputs import SCENARIO_TYPE

BASELINE = "uniform"  # every strategy is paired with it
ALL, DOMINANT, RARE = "all", "dominant", "rare"
GROUPS = (ALL, DOMINANT, RARE)
RUN_COLUMNS = ["strategy", "planner", "split", "observation"]
GROUP_COLUMNS = [*RUN_COLUMNS, "group", "estimate", "low", "high", "n"]
VERSUS_COLUMNS = [*RUN_COLUMNS, "group", *DIFF_COLUMNS[4:]]  # baseline_score .. reading
TYPE_COLUMNS = [*RUN_COLUMNS, SCENARIO_TYPE, "score", "n"]


@dataclass(frozen=True)
class RunGrid:
    """The runs a table covers: every planner x test split x observation model that was evaluated
    (``curate.runs``' planners, splits and observations; a run not evaluated is left out)."""

    planners: tuple[str, ...]
    splits: tuple[str, ...]
    observations: tuple[str, ...]

    @classmethod
    def of(cls, runs: CurateRunsConfig) -> "RunGrid":
        return cls(tuple(runs.planners), tuple(runs.splits), tuple(runs.observations))


@dataclass(frozen=True)
class CuratedEvals:
    """Every curated planner's run tables: ``tables[strategy][run stem]`` (the evaluate stage's
    rows, one a scenario). ``dominant_types``: the split stage's mask, by name."""

    tables: Mapping[str, Mapping[str, pd.DataFrame]]
    dominant_types: frozenset[str]

    @property
    def strategies(self) -> list[str]:
        return list(self.tables)


def dominant_types(root: Path) -> frozenset[str]:
    """The split stage's dominant types (``data/split/dominant_types.json``), empty when absent."""
    path = root / outputs.DOMINANT_TYPES
    return frozenset(json.loads(path.read_text())["dominant_types"]) if path.exists() else frozenset()


def read_curated_evals(runs_root: Path, strategies: Sequence[str], planners: Sequence[str], root: Path) -> CuratedEvals:
    """The tables under ``<runs_root>/<strategy>/eval/<planner>/`` (strategies without any left out)."""
    tables = {}
    for strategy in strategies:
        found = {}
        for planner in planners:
            found.update(eval_tables(runs_root / strategy / EVAL_DIR / planner))
        if found:
            tables[strategy] = found
    return CuratedEvals(tables, dominant_types(root))


def _groups(scores: pd.Series, dominant: frozenset[str]) -> dict[str, pd.Series]:
    """The scenario scores (keyed by SCENARIO_KEY) of each group."""
    is_dom = scores.index.get_level_values(SCENARIO_TYPE).isin(list(dominant))
    return {ALL: scores, DOMINANT: scores[is_dom], RARE: scores[~is_dom]}


def _runs(evals: CuratedEvals, grid: RunGrid):
    """(strategy, planner, split, observation, table) of every run present."""
    for strategy, tables in evals.tables.items():
        for planner in grid.planners:
            for split in grid.splits:
                for obs in grid.observations:
                    table = tables.get(run_stem(planner, obs, split))
                    if table is not None:
                        yield strategy, planner, split, obs, table


def group_scores(
    evals: CuratedEvals,
    grid: RunGrid,
    failed_as_zero: bool,
    cfg: BootstrapConfig,
) -> pd.DataFrame:
    """GROUP_COLUMNS: each run's score x100 over all / dominant / rare scenarios, with its interval."""
    rows = []
    for strategy, planner, split, obs, table in _runs(evals, grid):
        for group, s in _groups(keyed_scores(table, failed_as_zero), evals.dominant_types).items():
            rng = keyed_rng(cfg.seed, "mean", strategy, planner, split, obs, group)
            iv = mean_ci(s.to_numpy(np.float64), cfg.resamples, cfg.confidence, rng)
            est = [PERCENT * v if iv.n else np.nan for v in (iv.estimate, iv.low, iv.high)]
            rows.append([strategy, planner, split, obs, group, *est, iv.n])
    return pd.DataFrame(rows, columns=GROUP_COLUMNS)


def versus_uniform(
    evals: CuratedEvals,
    grid: RunGrid,
    failed_as_zero: bool,
    cfg: BootstrapConfig,
) -> pd.DataFrame:
    """VERSUS_COLUMNS: strategy - uniform (x100) per run and group, paired over the scenarios both
    ran (``reading`` says whether the interval excludes 0); nothing without a uniform run."""
    base_tables = evals.tables.get(BASELINE, {})
    rows = []
    for strategy, planner, split, obs, table in _runs(evals, grid):
        base = base_tables.get(run_stem(planner, obs, split))
        if strategy == BASELINE or base is None:
            continue
        both = pd.concat(
            [keyed_scores(base, failed_as_zero), keyed_scores(table, failed_as_zero)], axis=1, join="inner"
        )
        for group, pair in _groups(both, evals.dominant_types).items():
            if len(pair):
                rng = keyed_rng(cfg.seed, "versus", strategy, planner, split, obs, group)
                rows.append(
                    [strategy, planner, split, obs, group, *paired_row(pair.iloc[:, 0], pair.iloc[:, 1], cfg, rng)]
                )
    return pd.DataFrame(rows, columns=VERSUS_COLUMNS)


def type_scores(
    evals: CuratedEvals,
    grid: RunGrid,
    failed_as_zero: bool,
) -> pd.DataFrame:
    """TYPE_COLUMNS: each run's mean score x100 per scenario type (the heat map's cells)."""
    rows = []
    for strategy, planner, split, obs, table in _runs(evals, grid):
        s = keyed_scores(table, failed_as_zero)
        for t, part in s.groupby(level=SCENARIO_TYPE, sort=True):
            rows.append([strategy, planner, split, obs, t, PERCENT * float(part.mean()), len(part)])
    return pd.DataFrame(rows, columns=TYPE_COLUMNS)
