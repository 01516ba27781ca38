"""``reports/README.md``: the tables, figures and the data line, assembled from stage outputs.

Every number comes from a stage output read here; a missing output shows as "not run" / "not
produced" with its reason. ``build_readme`` is pure given its ``ReportInputs``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Optional

import pandas as pd

from cafe_ad.analysis import long_tail, outputs, paired
from cafe_ad.analysis.config import BootstrapConfig, ReportConfig
from cafe_ad.analysis.tables import TABLE1_COLUMNS, TABLE2_COLUMNS, build_table, frame_table, markdown_table
from cafe_ad.outputs import SCENARIO_TYPE
from cafe_ad.sim.metrics.config import MetricsConfig
from cafe_ad.sim.mining import CHALLENGE_TYPES

SPLIT_TITLES = {"hard": "Test14-hard", "random": "Test14-random"}


@dataclass(frozen=True)
class ReportInputs:
    """Everything the README shows.

    Attributes:
        eval_tables: {stem: evaluation table} of the runs that exist.
        analysis: the analyze summary json (None when absent).
        analysis_tables: {name: table} of the analysis Parquet that exist.
        figures: {name: path relative to the README} of the PNGs that exist.
        data_line: what the numbers were computed on.
        metrics_cfg, failed_as_zero: the evaluate stage's aggregation.
        bootstrap: the intervals' settings (``analyze.bootstrap``).
    """

    eval_tables: Mapping[str, pd.DataFrame]
    analysis: Optional[dict]
    analysis_tables: Mapping[str, pd.DataFrame]
    figures: Mapping[str, str]
    data_line: str
    metrics_cfg: MetricsConfig
    failed_as_zero: bool
    bootstrap: BootstrapConfig


def _figure(inputs: ReportInputs, name: str, caption: str) -> str:
    rel = inputs.figures.get(name)
    if rel is None:
        return f"_{caption}: not produced (see `missing` in reports/analysis.json)._"
    return f"![{caption}]({rel})"


def _missing(inputs: ReportInputs, analysis: str) -> str:
    if inputs.analysis is None:
        return "_The analyze stage has not run._"
    items = [m for m in inputs.analysis.get("missing", []) if m["analysis"] == analysis]
    return "\n".join(f"- not computed: `{m['input']}`: {m['reason']}" for m in items)


def _long_tail(inputs: ReportInputs) -> str:
    out = ["## Long tail vs score", "", _figure(inputs, "long_tail_score", "per-type score vs training count"), ""]
    table = inputs.analysis_tables.get("long_tail")
    if table is not None:
        gaps = long_tail.score_gaps(table)
        frame = pd.DataFrame(
            [
                {
                    "variant": v,
                    **{k: g[k] for k in ("dominant", "rare", "gap")},
                    "dominant types": g["num_dominant_types"],
                    "rare types": g["num_rare_types"],
                }
                for v, g in gaps.items()
            ]
        )
        out += ["Mean per-type score (x1) over dominant and rare types; gap = dominant - rare:", "", frame_table(frame)]
        lt = (inputs.analysis or {}).get("long_tail", {})
        if lt.get("gap_change") is not None:
            out += [
                "",
                f"Gap change {lt['compared']} - {lt['baseline']}: {lt['gap_change']:+.4f} (negative: the gap narrows).",
            ]
    out += ["", _missing(inputs, "long_tail")]
    return "\n".join(out)


def _intervals(cfg: ReportConfig, inputs: ReportInputs) -> str:
    conf = f"{100 * inputs.bootstrap.confidence:.0f}%"
    rows = [(r.label, r.planner) for r in cfg.table1_rows]
    scores = paired.score_intervals(
        inputs.eval_tables, rows, cfg.table1_splits, cfg.interval_observations, inputs.failed_as_zero, inputs.bootstrap
    )
    diffs = paired.paired_differences(
        inputs.eval_tables,
        cfg.pairs,
        cfg.table1_splits,
        cfg.interval_observations,
        inputs.failed_as_zero,
        inputs.bootstrap,
    )
    out = [
        "## Intervals over scenarios and paired differences",
        "",
        f"Scores x100 with their {conf} percentile-bootstrap interval over the split's scenarios "
        f"({inputs.bootstrap.resamples} resamples, seed {inputs.bootstrap.seed}):",
        "",
        frame_table(scores, "{:.1f}"),
        "",
        "Paired differences compared - baseline over the scenarios both ran (one resample draws the "
        "same scenarios for both):",
        "",
        frame_table(
            diffs.assign(**{c: diffs[c].map("{:+.1f}".format) for c in ("difference", "low", "high")}), "{:.1f}"
        ),
        "",
    ]
    outside = diffs[diffs["reading"] == paired.OUTSIDE]
    if len(diffs):
        which = "; ".join(
            f"{r.compared} vs {r.baseline} ({r.split}, {r.observation}) {r.difference:+.1f}"
            for r in outside.itertuples()
        )
        out.append(
            f"{len(outside)} of {len(diffs)} differences have an interval that excludes 0"
            + (f": {which}" if which else "")
            + ". An interval here is the noise of these scenarios for one training run; whether a "
            "difference survives another training seed is not in it (`make bench-seeds`, the "
            "project README's benchmark table). With n scenarios one scenario moves a score by up "
            "to 100/n points."
        )
    return "\n".join(out)


def _per_type(inputs: ReportInputs) -> str:
    out = [
        "## Per-type scores (Test14 challenge types)",
        "",
        _figure(inputs, "per_type_score", "per-type score of each planner"),
        "",
    ]
    res = (inputs.analysis or {}).get("per_type")
    if res is not None:
        total = len(CHALLENGE_TYPES)
        for split, absent in res["absent_types"].items():
            which = f": {', '.join(absent)}" if absent else ""
            out.append(
                f"- {SPLIT_TITLES.get(split, split)}: {len(absent)} of the {total} types have no scenario{which}."
            )
        out += [
            "",
            f"Each marker is the mean score of the type's scenarios (x100), its bar the "
            f"{100 * inputs.bootstrap.confidence:.0f}% bootstrap interval over them; with n = 1 the score is one "
            "scenario's and carries no interval, so two planners' scores on such a type differ by one "
            "scenario's outcome.",
        ]
    out += ["", _missing(inputs, "per_type")]
    return "\n".join(out)


def _relevance(inputs: ReportInputs) -> str:
    out = ["## Scenario-relevant channels (CSFI)", ""]
    res = (inputs.analysis or {}).get("relevance", {})
    for variant, r in res.items():
        out += [
            f"### {variant} (`{r['checkpoint']}`)",
            "",
            _figure(inputs, f"relevance_contribution_{variant}", f"{variant} contributions"),
            "",
            _figure(inputs, f"relevance_jaccard_{variant}", f"{variant} Jaccard"),
            "",
        ]
        frame = pd.DataFrame([{"pi_o": q, **v} for q, v in r["overlap"].items()])
        out += ["Mean Jaccard overlap of the relevant sets:", "", frame_table(frame), ""]
    out.append(_missing(inputs, "relevance"))
    return "\n".join(out)


def _pruning(inputs: ReportInputs) -> str:
    out = [
        "## APT token pruning",
        "",
        _figure(inputs, "pruning_kept_fraction", "kept fraction per layer and group"),
        "",
        _figure(inputs, "pruning_agent_distance", "kept vs pruned agents by distance"),
        "",
        _figure(inputs, "pruning_map_route", "on-route vs off-route pruning"),
        "",
    ]
    for variant, r in (inputs.analysis or {}).get("pruning", {}).items():
        frame = pd.DataFrame(
            [{"layer_group": k, "kept_fraction_valid": v} for k, v in r["kept_fraction_valid"].items()]
        )
        out += [f"{variant} (`{r['checkpoint']}`):", "", frame_table(frame), ""]
    out.append(_missing(inputs, "pruning"))
    return "\n".join(out)


def _stationary(inputs: ReportInputs) -> str:
    out = ["## Progress on stationary scenarios where the expert moves off", ""]
    t = inputs.analysis_tables.get("stationary_progress")
    if t is not None:
        allt = t[t[SCENARIO_TYPE] == "all"][["planner", "metric", "estimate", "low", "high", "n"]]
        out += [
            "Mean over the scenarios with a 95 % percentile-bootstrap interval (differences are paired):",
            "",
            frame_table(allt),
            "",
        ]
    out += [
        _figure(inputs, "stationary_ego_progress_along_expert_route", "progress"),
        "",
        _missing(inputs, "stationary"),
    ]
    return "\n".join(out)


def _examples(inputs: ReportInputs) -> str:
    out = [
        "## Examples (bird's-eye view)",
        "",
        _figure(inputs, "example_pruning", "pruning drops a distractor (red: pruned tokens)"),
        "",
    ]
    for name in sorted(n for n in inputs.figures if n.startswith("example_stationary_")):
        out += [_figure(inputs, name, name.removeprefix("example_stationary_") + " on a stationary scenario"), ""]
    out.append(_missing(inputs, "examples"))
    return "\n".join(out)


def _last_line(text: object) -> str:
    lines = [ln.strip() for ln in str(text or "").splitlines() if ln.strip()]
    return lines[-1].replace("|", "/") if lines else "no error recorded"


def _failures(inputs: ReportInputs) -> str:
    """Every failed simulation of the evaluation tables, with the last line of its error."""
    rule = "scored 0" if inputs.failed_as_zero else "left out of the scores (the devkit's aggregate)"
    rows = [
        {"run": stem, SCENARIO_TYPE: r.scenario_type, "token": r.token, "error": _last_line(r.traceback)}
        for stem, t in sorted(inputs.eval_tables.items())
        if "status" in t
        for r in t[t["status"] != "ok"].itertuples()
    ]
    out = ["## Failed simulations", ""]
    if not rows:
        return "\n".join(out + ["None: every simulation ran to its end."])
    return "\n".join(
        out
        + [
            f"{len(rows)} simulations failed; they are {rule} (`evaluate.failed_scenarios`).",
            "",
            frame_table(pd.DataFrame(rows)),
        ]
    )


def build_readme(cfg: ReportConfig, inputs: ReportInputs) -> str:
    """The README text."""
    parts = [
        "# CAFE-AD reproduction: results",
        "",
        "_Generated by `dvc repro` (stage `report`); do not edit._",
        "",
        inputs.data_line,
        "",
    ]
    for split in cfg.table1_splits:
        lines = build_table(
            cfg.table1_rows,
            TABLE1_COLUMNS,
            split,
            inputs.eval_tables,
            inputs.metrics_cfg,
            inputs.failed_as_zero,
            cfg.metrics_observation,
        )
        parts += [f"## Table I: {SPLIT_TITLES.get(split, split)}", "", markdown_table(lines, TABLE1_COLUMNS), ""]
    lines = build_table(
        cfg.table2_rows,
        TABLE2_COLUMNS,
        cfg.table2_split,
        inputs.eval_tables,
        inputs.metrics_cfg,
        inputs.failed_as_zero,
        cfg.metrics_observation,
    )
    parts += [
        f"## Table II: APT x CSFI ablation ({SPLIT_TITLES.get(cfg.table2_split, cfg.table2_split)})",
        "",
        markdown_table(lines, TABLE2_COLUMNS, "Variant"),
        "",
        f"Scores and metric columns x100; metric columns from the {cfg.metrics_observation} run.",
        "",
    ]
    parts += [
        _intervals(cfg, inputs),
        "",
        _per_type(inputs),
        "",
        _failures(inputs),
        "",
        _long_tail(inputs),
        "",
        _relevance(inputs),
        "",
        _pruning(inputs),
        "",
        _stationary(inputs),
        "",
        _examples(inputs),
        "",
    ]
    return "\n".join(parts)


def figures_relative_to(readme: Path, root: Path) -> dict[str, str]:
    """{figure name: path relative to the README's folder} of the analysis PNGs under ``root``."""
    folder = Path(root) / outputs.FIGURES_DIR
    base = (Path(root) / readme).parent
    return {p.stem: os.path.relpath(p, base) for p in sorted(folder.glob("*.png"))} if folder.is_dir() else {}


def data_line(synthetic: bool, data_root: str, sizes: Mapping[str, Any], seeds: Mapping[str, Any]) -> str:
    """ "Computed on ...": the world, the sizes and the seeds."""
    world = "the synthetic nuPlan-format world" if synthetic else "real nuPlan data"
    size = ", ".join(f"{k} {v}" for k, v in sizes.items() if v is not None) or "sizes unknown"
    seed = ", ".join(f"{k} {v}" for k, v in seeds.items())
    return f"**Data:** computed on {world} (`{data_root}`); {size}; seeds: {seed}."
