"""The closed-loop half of ``reports/curation.md``: tables and figures of the curated planners.

``closed_loop_section`` turns ``cafe_ad/analysis/curation_results.py``'s tables into Markdown (every score
with its interval over scenarios, every difference to ``uniform`` with its paired interval and a
reading) and draws the two figures per run: the score per type (types x strategies heat map) and
the training count of a type against its score, one marker per strategy.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import pandas as pd

from cafe_ad.analysis.config import BootstrapConfig
from cafe_ad.analysis.curation_results import (
    GROUPS,
    CuratedEvals,
    RunGrid,
    group_scores,
    type_scores,
    versus_uniform,
)
from cafe_ad.analysis.paired import OUTSIDE
from cafe_ad.analysis.plots import long_tail_scatter, score_heatmap
from cafe_ad.analysis.tables import run_stem
from cafe_ad.curation.manifest import Manifest
from cafe_ad.outputs import CURATION_FIGURES_DIR as FIGURES_DIR
from cafe_ad.outputs import SCENARIO_TYPE

SEEDS_NOTE = (
    "One training seed per strategy: the intervals are the test scenarios' noise for that one "
    "training run, not the spread over training seeds (the study measures that spread for the "
    "uncurated split: reports/study/README.md)."
)


def _cell(row: pd.Series) -> str:
    if not row["n"]:
        return "-"
    return f"{row['estimate']:.1f} [{row['low']:.1f}, {row['high']:.1f}] (n {int(row['n'])})"


def _run_label(planner: str, split: str, obs: str) -> str:
    return f"{planner}, {obs}, Test14-{split}" if split in ("hard", "random") else f"{planner}, {obs}, {split}"


def figure_paths(planner: str, split: str, obs: str) -> tuple[Path, Path]:
    stem = run_stem(planner, obs, split)
    return FIGURES_DIR / f"types_{stem}.png", FIGURES_DIR / f"count_vs_score_{stem}.png"


def draw_figures(
    types: pd.DataFrame, manifests: Mapping[str, Manifest], dominant: frozenset[str], root: Path
) -> list[Path]:
    """Both figures of every run in ``types`` (TYPE_COLUMNS) under ``root``; their relative paths."""
    written = []
    for (planner, split, obs), run in types.groupby(["planner", "split", "observation"], sort=True):
        heat_path, scatter_path = figure_paths(planner, split, obs)
        grid = run.pivot(index=SCENARIO_TYPE, columns="strategy", values="score")
        grid = grid[[s for s in manifests if s in grid.columns] + [s for s in grid.columns if s not in manifests]]
        label = _run_label(planner, split, obs)
        score_heatmap(grid, [t in dominant for t in grid.index], root / heat_path, f"Score per type: {label}")
        scatter = run.assign(
            variant=run["strategy"],
            train_count=[
                manifests[s].counts.get(t, 0) if s in manifests else 0
                for s, t in zip(run["strategy"], run[SCENARIO_TYPE])
            ],
            score=run["score"] / 100.0,
            dominant=run[SCENARIO_TYPE].isin(list(dominant)),
        )
        long_tail_scatter(
            scatter, root / scatter_path, f"Training scenarios of a type vs its score: {label} (red: dominant)"
        )
        written += [heat_path, scatter_path]
    return written


def closed_loop_section(
    evals: CuratedEvals,
    manifests: Mapping[str, Manifest],
    grid: RunGrid,
    failed_as_zero: bool,
    cfg: BootstrapConfig,
    root: Path,
) -> list[str]:
    """The Markdown lines (figures written under ``root``)."""
    lines = ["## Closed loop: the planners trained on each split", ""]
    if not evals.tables:
        return lines + ["No curated planner was evaluated (run train_curated and evaluate_curated).", ""]
    groups = group_scores(evals, grid, failed_as_zero, cfg)
    versus = versus_uniform(evals, grid, failed_as_zero, cfg)
    types = type_scores(evals, grid, failed_as_zero)
    dom = ", ".join(sorted(evals.dominant_types)) or "none"
    lines += [
        f"Score x100 [{cfg.confidence:.0%} bootstrap interval over scenarios] (n scenarios). Dominant: "
        f"test scenarios of a type dominant in the split stage's mask ({dom}); rare: the others. "
        f"{SEEDS_NOTE}",
        "",
        "| strategy | run | " + " | ".join(GROUPS) + " |",
        "|---|---|" + "---|" * len(GROUPS),
    ]
    for (strategy, planner, split, obs), g in groups.groupby(
        ["strategy", "planner", "split", "observation"], sort=False
    ):
        cells = [_cell(g[g["group"] == name].iloc[0]) if (g["group"] == name).any() else "-" for name in GROUPS]
        lines.append(f"| {strategy} | {_run_label(planner, split, obs)} | " + " | ".join(cells) + " |")
    lines += ["", "### Difference to uniform, paired over the same scenarios", ""]
    if versus.empty:
        lines += ["No strategy has a uniform run to pair with.", ""]
    else:
        lines += ["| strategy | run | group | uniform | strategy | difference [interval] | n | reading |"]
        lines += ["|---|---|---|---:|---:|---|---:|---|"]
        for r in versus.itertuples():
            lines.append(
                f"| {r.strategy} | {_run_label(r.planner, r.split, r.observation)} | {r.group} | "
                f"{r.baseline_score:.1f} | {r.compared_score:.1f} | {r.difference:+.1f} [{r.low:+.1f}, {r.high:+.1f}] | "
                f"{r.n} | {r.reading} |"
            )
        outside = versus[versus["reading"] == OUTSIDE]
        lines += ["", _reading(outside, len(versus)), ""]
    for path in draw_figures(types, manifests, evals.dominant_types, root):
        lines += [f"![{path.stem}]({path.relative_to(FIGURES_DIR.parent)})", ""]
    return lines


def _reading(outside: pd.DataFrame, total: int) -> str:
    """One sentence: which differences lie outside their intervals."""
    if outside.empty:
        return f"None of the {total} differences to uniform lies outside its interval: this run does not tell the strategies apart."
    named = "; ".join(
        f"{r.strategy} {r.group} ({_run_label(r.planner, r.split, r.observation)}) {r.difference:+.1f}"
        for r in outside.itertuples()
    )
    return (
        f"{len(outside)} of the {total} differences lie outside their intervals: {named}. "
        "With one training seed, a difference outside the scenario interval may still be seed noise."
    )
