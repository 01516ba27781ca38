"""``cafe-ad report``: write ``reports/README.md`` from the evaluation and analysis outputs, and
execute the analysis notebooks on the run's outputs, rendered to ``reports/notebooks/<name>.html``.

Table I (per mine split) and Table II (the ablation) come from ``data/eval/*.parquet`` through
the evaluate stage's own aggregation; figures and numbers of the analyses from
``data/analysis/*.parquet``, ``reports/analysis/*.png`` and ``reports/analysis.json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

from cafe_ad.analysis import outputs
from cafe_ad.analysis.config import AnalyzeConfig, ReportConfig
from cafe_ad.analysis.notebooks import load_notebooks_config, render_notebooks
from cafe_ad.analysis.readme import ReportInputs, build_readme, data_line, figures_relative_to
from cafe_ad.config import DEFAULT_PARAMS, load_section, read_yaml
from cafe_ad.io import write_text
from cafe_ad.nuplan.roots import DataConfig, real_root
from cafe_ad.scenarios import paths
from cafe_ad.sim.metrics.config import EvaluateConfig, MetricsConfig
from cafe_ad.stages.evaluate import EVAL_DIR, split_path

CACHE_SUMMARY = "summary.json"  # written by the cache stage in cache.out_dir


def _json(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.exists() else None


def collect_inputs(root: Path, params: Path) -> ReportInputs:
    """Read every output the README shows (absent ones are simply not in the mappings)."""
    evals = {p.stem: pd.read_parquet(p) for p in sorted((root / EVAL_DIR).glob("*.parquet"))}
    tables = {n: t for n in outputs.TABLES if (t := outputs.read_table(root, n)) is not None}
    raw = read_yaml(params)
    data = load_section(DataConfig, "data", params)
    real = real_root(data)
    split = _json(root / paths.SPLIT_REPORT) or {}
    cache = _json(root / raw["cache"]["out_dir"] / CACHE_SUMMARY) or {}
    sizes = {"logs": split.get("num_logs"), "train scenarios": split.get("num_train"),
             "val": split.get("num_val"), "test": split.get("num_test"),
             "cached samples": cache.get("samples_built")}
    for name, label in (("hard", "Test14-hard"), ("random", "Test14-random"), ("stationary", "stationary set")):
        p = root / split_path(name)
        sizes[label] = len(pd.read_parquet(p, columns=["token"])) if p.exists() else None
    acfg = load_section(AnalyzeConfig, "analyze", params)
    seeds = {"synth": raw["synth"]["seed"], "split": raw["split"]["seed"], "mine": raw["mine"]["seed"],
             "train": raw.get("train", {}).get("seed"), "csfi": raw.get("model", {}).get("csfi_seed"),
             "analysis sample": acfg.sample.seed,
             "bootstrap": acfg.bootstrap.seed}
    line = data_line(real is None, str(real if real is not None else data.synthetic_root), sizes, seeds)
    return ReportInputs(evals, _json(root / outputs.SUMMARY), tables, figures_relative_to(outputs.README, root),
                        line, load_section(MetricsConfig, "metrics", params),
                        load_section(EvaluateConfig, "evaluate", params).failed_as_zero)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params file")
    p.add_argument("--out-root", type=Path, default=Path("."), help="folder the inputs and outputs live under")


def run(args: argparse.Namespace) -> int:
    cfg = load_section(ReportConfig, "report", args.params)
    text = build_readme(cfg, collect_inputs(args.out_root, args.params))
    write_text(args.out_root / outputs.README, text)
    print(f"report: wrote {outputs.README} ({len(text.splitlines())} lines)")
    for nb in render_notebooks(args.out_root, load_notebooks_config(args.params)):
        print(f"report: executed and rendered {nb.path} ({nb.bytes / 1e3:.0f} kB, {nb.seconds:.1f} s)")
    return 0
