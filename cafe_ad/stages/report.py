"""``cafe-ad report``: write ``reports/README.md`` from the evaluation and analysis outputs,
``reports/curation.md`` from the curated splits' manifests (cafe_ad/curation/report.py) and the
curated planners' evaluations (cafe_ad/analysis/curation_closed_loop.py, figures in reports/curation/), and
execute the analysis notebooks on the run's outputs, rendered to ``reports/notebooks/<name>.html``.

Table I (per mine split) and Table II (the ablation) come from ``data/eval/*.parquet`` through
the evaluate stage's own aggregation; figures and numbers of the analyses from
``data/analysis/*.parquet``, ``reports/analysis/*.png`` and ``reports/analysis.json``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from cafe_ad import outputs
from cafe_ad.analysis import outputs as analysis_outputs
from cafe_ad.analysis.config import AnalyzeConfig, ReportConfig
from cafe_ad.analysis.curation_closed_loop import closed_loop_section
from cafe_ad.analysis.curation_results import RunGrid, read_curated_evals
from cafe_ad.analysis.notebooks import load_notebooks_config, render_notebooks
from cafe_ad.analysis.readme import (
    ReportInputs,
    build_readme,
    data_line,
    figures_relative_to,
)
from cafe_ad.config import DEFAULT_PARAMS, load_section, load_value
from cafe_ad.curation.report import read_manifests, render
from cafe_ad.curation.runs import load_runs_config
from cafe_ad.io import write_text
from cafe_ad.nuplan.roots import DataConfig, real_root
from cafe_ad.outputs import CacheSummary, SplitReport, read_json
from cafe_ad.sim.metrics.config import MetricsConfig, failed_as_zero


def collect_inputs(root: Path, params: Path) -> ReportInputs:
    """Read every output the README shows (absent ones are simply not in the mappings)."""
    evals = {p.stem: pd.read_parquet(p) for p in sorted((root / outputs.EVAL_DIR).glob("*.parquet"))}
    tables = {n: t for n in analysis_outputs.TABLES if (t := analysis_outputs.read_table(root, n)) is not None}
    data = load_section(DataConfig, "data", params)
    real = real_root(data)
    split = SplitReport.read(root)
    cache = CacheSummary.read(root / outputs.cache_dir(params))
    sizes = {
        "logs": split.num_logs if split is not None else None,
        "train scenarios": split.num_train if split is not None else None,
        "val": split.num_val if split is not None else None,
        "test": split.num_test if split is not None else None,
        "cached samples": cache.samples_built if cache is not None else None,
    }
    for name, label in (("hard", "Test14-hard"), ("random", "Test14-random"), ("stationary", "stationary set")):
        p = root / outputs.mined_split_path(name)
        sizes[label] = len(pd.read_parquet(p, columns=[outputs.TOKEN])) if p.exists() else None
    # one key each, as dvc.yaml declares them for this stage (the owning stages validate the sections)
    seeds = {
        label: load_value(params, key, int)
        for label, key in (
            ("synth", "synth.seed"),
            ("split", "split.seed"),
            ("mine", "mine.seed"),
            ("train", "train.seed"),
            ("csfi", "model.csfi_seed"),
            ("analysis sample", "analyze.sample.seed"),
            ("bootstrap", "analyze.bootstrap.seed"),
        )
    }
    line = data_line(real is None, str(real if real is not None else data.synthetic_root), sizes, seeds)
    return ReportInputs(
        evals,
        read_json(root / outputs.ANALYSIS_SUMMARY),
        tables,
        figures_relative_to(outputs.README, root),
        line,
        load_section(MetricsConfig, "metrics", params),
        failed_as_zero(params),
        load_section(AnalyzeConfig, "analyze", params).bootstrap,
    )


def write_curation_page(root: Path, params: Path) -> Path:
    """``reports/curation.md`` under ``root``: the curated splits, and the curated planners'
    closed-loop section with its figures when they were evaluated (benchmarks/curation_study.py
    writes the same page)."""
    strategies = tuple(load_value(params, "curate.strategies", tuple[str, ...]))
    manifests = read_manifests(root / outputs.curate_dir(params), strategies)
    runs = load_runs_config(params)
    evals = read_curated_evals(root / runs.root, runs.strategies, runs.planners, root)
    closed = closed_loop_section(
        evals, manifests, RunGrid.of(runs), failed_as_zero(params),
        load_section(AnalyzeConfig, "analyze", params).bootstrap, root,
    ) if evals.tables else []  # fmt: skip
    write_text(root / outputs.CURATION_REPORT, render(manifests, [s for s in strategies if s not in manifests], closed))
    print(
        f"report: wrote {outputs.CURATION_REPORT} ({len(manifests)} of {len(strategies)} strategies, "
        f"{len(evals.tables)} with curated planners)"
    )
    return root / outputs.CURATION_REPORT


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params file")
    p.add_argument("--out-root", type=Path, default=Path("."), help="folder the inputs and outputs live under")


def run(args: argparse.Namespace) -> int:
    cfg = load_section(ReportConfig, "report", args.params)
    text = build_readme(cfg, collect_inputs(args.out_root, args.params))
    write_text(args.out_root / outputs.README, text)
    print(f"report: wrote {outputs.README} ({len(text.splitlines())} lines)")
    write_curation_page(args.out_root, args.params)
    for nb in render_notebooks(args.out_root, load_notebooks_config(args.params)):
        print(f"report: executed and rendered {nb.path} ({nb.bytes / 1e3:.0f} kB, {nb.seconds:.1f} s)")
    return 0
