"""The analyze stage's tables and figures and their writers. The folders and documents are
declared in ``cafe_ad.outputs`` (tested against dvc.yaml); ``cafe_ad.db`` builds a view per table.

Parquet tables (``data/analysis/``), one row per:
- relevance_channels: (variant, checkpoint, scenario type, pi_o, channel) -- relevance.channel_table
- relevance_jaccard: (variant, pi_o, type pair) on the final checkpoint -- relevance.jaccard_table
- relevance_stability: (variant, pi_o, type, epoch pair) -- relevance.stability_table
- pruning_groups: (variant, sample, layer, group) counts -- pruning.group_rows
- pruning_agents / pruning_map: (variant, sample, token, layer) -- pruning.agent_rows / map_rows
- stationary_progress: (planner or difference, type, metric) with intervals -- stationary
- long_tail: (variant, type) score and training count -- long_tail.long_tail_table
- per_type_scores: (planner, split, challenge type) score with interval -- per_type.per_type_table
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from cafe_ad.io import write_json, write_parquet
from cafe_ad.outputs import ANALYSIS_DIR, README  # noqa: F401  (re-exported)
from cafe_ad.outputs import ANALYSIS_FIGURES_DIR as FIGURES_DIR  # noqa: F401
from cafe_ad.outputs import ANALYSIS_SUMMARY as SUMMARY
from cafe_ad.outputs import ANALYSIS_TABLES as TABLES  # noqa: F401  (re-exported)
from cafe_ad.outputs import analysis_figure_path as figure_path  # noqa: F401
from cafe_ad.outputs import analysis_table_path as table_path

FINAL_EPOCH = -1  # ``epoch`` of a final checkpoint whose name carries no epoch


def write_table(out_root: Path, name: str, frame: pd.DataFrame) -> Path:
    """Write one analysis table atomically under ``out_root``."""
    path = Path(out_root) / table_path(name)
    write_parquet(path, frame.reset_index(drop=True))
    return path


def read_table(root: Path, name: str) -> pd.DataFrame | None:
    """One analysis table, or None when the analyze stage did not write it."""
    path = Path(root) / table_path(name)
    return pd.read_parquet(path) if path.exists() else None


def write_summary(out_root: Path, summary: dict[str, Any]) -> Path:
    path = Path(out_root) / SUMMARY
    write_json(path, summary)
    return path
