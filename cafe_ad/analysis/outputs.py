"""Fixed names of the analyze and report stage outputs (relative to the repository root), and
their writers. dvc.yaml lists the same names; ``cafe_ad.db`` builds DuckDB views over them.

Parquet tables (``data/analysis/``), one row per:
- relevance_channels: (variant, checkpoint, scenario type, pi_o, channel) -- relevance.channel_table
- relevance_jaccard: (variant, pi_o, type pair) on the final checkpoint -- relevance.jaccard_table
- relevance_stability: (variant, pi_o, type, epoch pair) -- relevance.stability_table
- pruning_groups: (variant, sample, layer, group) counts -- pruning.group_rows
- pruning_agents / pruning_map: (variant, sample, token, layer) -- pruning.agent_rows / map_rows
- stationary_progress: (planner or difference, type, metric) with intervals -- stationary
- long_tail: (variant, type) score and training count -- long_tail.long_tail_table
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from cafe_ad.io import write_json, write_parquet

ANALYSIS_DIR = Path("data/analysis")
FIGURES_DIR = Path("reports/analysis")
SUMMARY = Path("reports/analysis.json")  # DVC metrics: what was computed, what was missing, key numbers
README = Path("reports/README.md")

TABLES = ("relevance_channels", "relevance_jaccard", "relevance_stability", "pruning_groups",
          "pruning_agents", "pruning_map", "stationary_progress", "long_tail")
FINAL_EPOCH = -1  # ``epoch`` of a final checkpoint whose name carries no epoch


def table_path(name: str) -> Path:
    """``data/analysis/<name>.parquet`` for one of TABLES."""
    if name not in TABLES:
        raise ValueError(f"unknown analysis table {name!r}; known: {', '.join(TABLES)}")
    return ANALYSIS_DIR / f"{name}.parquet"


def write_table(out_root: Path, name: str, frame: pd.DataFrame) -> Path:
    """Write one analysis table atomically under ``out_root``."""
    path = Path(out_root) / table_path(name)
    write_parquet(path, frame.reset_index(drop=True))
    return path


def read_table(root: Path, name: str) -> pd.DataFrame | None:
    """One analysis table, or None when the analyze stage did not write it."""
    path = Path(root) / table_path(name)
    return pd.read_parquet(path) if path.exists() else None


def figure_path(name: str) -> Path:
    """``reports/analysis/<name>.png``."""
    return FIGURES_DIR / f"{name}.png"


def write_summary(out_root: Path, summary: dict[str, Any]) -> Path:
    path = Path(out_root) / SUMMARY
    write_json(path, summary)
    return path
