"""The report's comparison tables, built from evaluation tables by pure functions.

An evaluation table is the evaluate stage's Parquet (one row per scenario, every metric), keyed
here by its stem ``<planner>_<observation>_<split>``. A cell is computed from the run it needs
(scores from the reactive / non-reactive run, per-metric columns from ``metrics_observation``)
with the evaluate stage's own aggregation (``metrics_document``), printed x100. A run that is
missing leaves its cells "not run" and the row names the missing file: never a number.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Mapping, Optional, Sequence

import pandas as pd

from cafe_ad.analysis.config import TableRow
from cafe_ad.sim.metrics.config import MetricsConfig
from cafe_ad.sim.results import metrics_document

NOT_RUN = "not run"
PERCENT = 100.0  # papers print scores x100
DECIMALS = 2


class Source(enum.Enum):
    """Which run a column reads."""

    REACTIVE = "reactive"  # CLS-R score
    NONREACTIVE = "nonreactive"  # CLS-NR score
    OPEN_LOOP = "open_loop"  # OLS score (the ego replays the log)
    METRICS = "metrics"  # the report's metrics_observation run


@dataclass(frozen=True)
class ReportColumn:
    """A table column: header, source run and the key (``score`` or a metric name)."""

    header: str
    source: Source
    key: str


SCORE_KEY = "score"
TABLE1_COLUMNS = (
    ReportColumn("R-Score", Source.REACTIVE, SCORE_KEY),
    ReportColumn("Collisions", Source.METRICS, "no_ego_at_fault_collisions"),
    ReportColumn("TTC", Source.METRICS, "time_to_collision_within_bound"),
    ReportColumn("Drivable", Source.METRICS, "drivable_area_compliance"),
    ReportColumn("Comfort", Source.METRICS, "ego_is_comfortable"),
    ReportColumn("Progress", Source.METRICS, "ego_progress_along_expert_route"),
    ReportColumn("Speed", Source.METRICS, "speed_limit_compliance"),
    ReportColumn("NR-Score", Source.NONREACTIVE, SCORE_KEY),
    ReportColumn("OLS", Source.OPEN_LOOP, SCORE_KEY),
)
TABLE2_COLUMNS = (
    ReportColumn("R-Score", Source.REACTIVE, SCORE_KEY),
    ReportColumn("Collisions", Source.METRICS, "no_ego_at_fault_collisions"),
    ReportColumn("Comfort", Source.METRICS, "ego_is_comfortable"),
    ReportColumn("Progress", Source.METRICS, "ego_progress_along_expert_route"),
    ReportColumn("NR-Score", Source.NONREACTIVE, SCORE_KEY),
)


def run_stem(planner: str, observation: str, split: str) -> str:
    """The evaluate stage's output stem of one run."""
    return f"{planner}_{observation}_{split}"


@dataclass(frozen=True)
class TableLine:
    """One computed row: label, one cell per column (a float x100 or None = not run), and notes
    (the missing runs and the scenario counts behind the numbers)."""

    label: str
    cells: tuple[Optional[float], ...]
    notes: str


def _observation(source: Source, metrics_observation: str) -> str:
    return metrics_observation if source is Source.METRICS else source.value


def build_table(
    rows: Sequence[TableRow],
    columns: Sequence[ReportColumn],
    split: str,
    tables: Mapping[str, pd.DataFrame],
    cfg: MetricsConfig,
    failed_as_zero: bool,
    metrics_observation: str,
) -> list[TableLine]:
    """The lines of one table on ``split`` from the available evaluation ``tables``."""
    out = []
    for row in rows:
        docs: dict[str, dict] = {}
        missing: list[str] = []
        for col in columns:
            obs = _observation(col.source, metrics_observation)
            stem = run_stem(row.planner, obs, split)
            if obs in docs or stem in missing:
                continue
            if stem in tables:
                docs[obs] = metrics_document(tables[stem], cfg, failed_as_zero)
            else:
                missing.append(stem)
        cells = []
        for col in columns:
            doc = docs.get(_observation(col.source, metrics_observation))
            if doc is None:
                cells.append(None)
                continue
            value = doc["score"] if col.key == SCORE_KEY else doc["metrics"][col.key]
            cells.append(PERCENT * float(value))
        notes = [f"{NOT_RUN}: {', '.join(m + '.parquet' for m in missing)} missing"] if missing else []
        counts = sorted({(obs, d["num_scenarios"], d["num_failed"]) for obs, d in docs.items()})
        notes += [f"{obs}: {n} scenarios" + (f", {f} failed" if f else "") for obs, n, f in counts]
        out.append(TableLine(row.label, tuple(cells), "; ".join(notes)))
    return out


def format_cell(value: Optional[float]) -> str:
    if value is None:
        return NOT_RUN
    return "nan" if math.isnan(value) else f"{value:.{DECIMALS}f}"


def markdown_table(lines: Sequence[TableLine], columns: Sequence[ReportColumn], first_header: str = "Planner") -> str:
    """The lines as a GitHub markdown table with a notes column."""
    head = [first_header, *(c.header for c in columns), "Notes"]
    out = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] + [":---:"] * len(columns) + ["---"]) + "|"]
    for line in lines:
        out.append("| " + " | ".join([line.label, *(format_cell(v) for v in line.cells), line.notes]) + " |")
    return "\n".join(out)


def frame_table(frame: pd.DataFrame, float_format: str = "{:.3f}") -> str:
    """A small DataFrame as a markdown table (floats formatted, NaN shown as 'nan')."""
    if frame.empty:
        return "_(no rows)_"
    cols = list(frame.columns)
    out = ["| " + " | ".join(map(str, cols)) + " |", "|" + "|".join(["---"] * len(cols)) + "|"]
    for rec in frame.itertuples(index=False):
        cells = [float_format.format(v) if isinstance(v, float) else str(v) for v in rec]
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)
