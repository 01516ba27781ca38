"""Fixed output names of the extract and split stages (relative to the repository root).

dvc.yaml lists the same names; ``cafe_ad.db`` builds its DuckDB views over them.
"""

from __future__ import annotations

from pathlib import Path

SCENARIOS = Path("data/scenarios/scenarios.parquet")  # one row per (token, scenario type)
LOGS = Path("data/scenarios/logs.parquet")  # one row per log database, with an error column
SCENARIO_STATS = Path("reports/scenario_stats.json")  # DVC metrics
LONG_TAIL_PLOT = Path("reports/long_tail.png")  # DVC plot

SPLIT = Path("data/split/split.parquet")  # token, log_name, scenario_type, split, type_id, dominant
SCENARIO_TYPES = Path("data/split/scenario_types.json")  # type -> id, sorted by name
DOMINANT_TYPES = Path("data/split/dominant_types.json")  # the paper's above-mean mask
SPLIT_REPORT = Path("reports/split.json")  # DVC metrics: sizes, unknown tokens of the list
