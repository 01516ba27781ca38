"""A study's scenario scores, kept with its report, and two studies compared over them.

A published study holds its summaries; without the score of every scenario two studies (another
trajectory frame, another budget) can only be compared by their intervals, which is weaker than
pairing: both ran the same mined scenarios when they share the world, and a paired bootstrap
removes the scenarios' own difficulty from the difference. ``scenario_scores.csv`` (one row a
scenario of a run, every seed's runs) goes beside the study's README for that.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np
import pandas as pd

from cafe_ad.analysis.bootstrap import keyed_rng
from cafe_ad.analysis.config import BootstrapConfig
from cafe_ad.analysis.paired import DIFF_COLUMNS, keyed_scores, paired_row
from cafe_ad.outputs import SCENARIO_KEY
from cafe_ad.sim.metrics.aggregate import SCORE

SEED, PLANNER, OBSERVATION, SPLIT, STATUS = "seed", "planner", "observation", "split", "status"
RUN_KEY = (SEED, PLANNER, OBSERVATION, SPLIT)  # one evaluation run of one trained seed
SCORE_TABLE_COLUMNS = (*RUN_KEY, *SCENARIO_KEY, STATUS, SCORE)
N_BASELINE, N_COMPARED = "n_baseline", "n_compared"  # each run's counted scenarios, shared or not
ACROSS_COLUMNS = [*RUN_KEY, *DIFF_COLUMNS[4:], N_BASELINE, N_COMPARED]  # DIFF_COLUMNS' scores onwards
SCENARIO_SCORES_FILE = "scenario_scores.csv"  # SCORE_TABLE_COLUMNS, beside a published study's README


def eval_tables(root: Path) -> dict[str, pd.DataFrame]:
    """The evaluate stage's run tables under ``root/data/eval``, keyed by their file stem."""
    return {p.stem: pd.read_parquet(p) for p in sorted((root / "data" / "eval").glob("*.parquet"))}


def scenario_scores(seed_roots: Mapping[int, Path]) -> pd.DataFrame:
    """SCORE_TABLE_COLUMNS for every run of every seed (training seed -> its evaluation root),
    sorted by run and scenario so that the same runs give the same file."""
    parts = []
    for seed, root in sorted(seed_roots.items()):
        for table in eval_tables(root).values():
            part = table.loc[:, [PLANNER, OBSERVATION, SPLIT, *SCENARIO_KEY, STATUS, SCORE]].copy()
            part.insert(0, SEED, seed)
            parts.append(part)
    if not parts:
        return pd.DataFrame(columns=list(SCORE_TABLE_COLUMNS))
    out = pd.concat(parts, ignore_index=True)
    return out.sort_values([*RUN_KEY, *SCENARIO_KEY], kind="stable").reset_index(drop=True)


def read_scenario_scores(path: Path) -> pd.DataFrame:
    """A ``scenario_scores.csv``; a file without the columns is named in the error. Text columns
    stay text (a hex token of digits only must not become a number)."""
    text = {c: str for c in (PLANNER, OBSERVATION, SPLIT, *SCENARIO_KEY, STATUS)}
    table = pd.read_csv(
        path, dtype={SEED: np.int64, SCORE: np.float64, **text}, keep_default_na=False, na_values={SCORE: [""]}
    )
    missing = [c for c in SCORE_TABLE_COLUMNS if c not in table.columns]
    if missing:
        raise ValueError(f"{path}: not a study's scenario scores, missing columns {missing}")
    return table


def paired_across(
    baseline: pd.DataFrame, compared: pd.DataFrame, failed_as_zero: bool, cfg: BootstrapConfig
) -> pd.DataFrame:
    """compared - baseline (x100) for every run (RUN_KEY) both tables hold, paired over the
    scenarios both ran (ACROSS_COLUMNS; ``reading`` says whether the interval excludes 0). Runs
    of one table only are left out; ``n`` tells how many scenarios paired, ``n_baseline`` and
    ``n_compared`` how many each run counted (fewer paired: the worlds or mined sets differ)."""
    runs = compared.groupby(list(RUN_KEY), sort=True)
    rows = []
    for key, base in baseline.groupby(list(RUN_KEY), sort=True):
        if key not in runs.groups:
            continue
        a, b = keyed_scores(base, failed_as_zero), keyed_scores(runs.get_group(key), failed_as_zero)
        both = pd.concat([a, b], axis=1, join="inner")
        rng = keyed_rng(cfg.seed, "across", *key)
        rows.append([*key, *paired_row(both.iloc[:, 0], both.iloc[:, 1], cfg, rng), len(a), len(b)])
    return pd.DataFrame(rows, columns=ACROSS_COLUMNS)
