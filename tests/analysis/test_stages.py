"""The analyze and report stages on a constructed miniature of the upstream outputs."""

import dataclasses
import json
from pathlib import Path

import pandas as pd
import pytest

from cafe_ad import outputs as paths
from cafe_ad.analysis import outputs
from cafe_ad.analysis.config import AnalyzeConfig, ReportConfig
from cafe_ad.analysis.pipeline import AnalyzeInputs, run_analyze
from cafe_ad.analysis.readme import ReportInputs, build_readme
from cafe_ad.config import load_section
from cafe_ad.db import connect, views
from cafe_ad.sim.metrics.config import MetricsConfig
from tests.analysis.builders import write_world

PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"
BOOT = load_section(AnalyzeConfig, "analyze", PARAMS).bootstrap
INPUTS = AnalyzeInputs(
    Path("data/train"),
    Path("data/eval"),
    Path("data/cache"),
    paths.SCENARIOS,
    paths.DOMINANT_TYPES,
    ("stationary", "stationary_in_traffic"),
    20,
    True,
)


def small_config() -> AnalyzeConfig:
    cfg = load_section(AnalyzeConfig, "analyze", PARAMS)
    return dataclasses.replace(
        cfg,
        sample=dataclasses.replace(cfg.sample, per_type=2, batch_size=8),
        relevance=dataclasses.replace(cfg.relevance, variants=("cafe",)),
        pruning=dataclasses.replace(cfg.pruning, variants=("cafe",)),
        bootstrap=dataclasses.replace(cfg.bootstrap, resamples=200),
    )


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    root = tmp_path_factory.mktemp("world")
    write_world(root, variants=("pluto", "cafe"))
    doc = run_analyze(small_config(), INPUTS, root)
    return root, doc


def test_analyze_writes_every_output_it_has_inputs_for(world):
    root, doc = world
    for name in outputs.TABLES:
        assert (root / outputs.table_path(name)).exists(), name
    assert (root / outputs.figure_path("example_pruning")).exists()
    assert (root / outputs.figure_path("example_stationary_cafe")).exists()
    assert (root / outputs.figure_path("per_type_score")).exists()
    summary = json.loads((root / outputs.SUMMARY).read_text())
    assert summary["sample"]["num_samples"] == 8
    assert summary["long_tail"]["gaps"]["cafe"]["num_dominant_types"] == 2
    # the world's scenarios cover 3 of the 14 challenge types (following, stationary_in_traffic, left turn)
    assert len(summary["per_type"]["absent_types"]["hard"]) == 11
    con = connect(root)
    assert {"relevance_channels", "pruning_agents", "long_tail"} <= set(views(con))
    n = con.execute("SELECT count(DISTINCT scenario_type) FROM relevance_channels").fetchone()[0]
    assert n == 4


def test_missing_inputs_are_recorded_not_invented(tmp_path):
    doc = run_analyze(small_config(), INPUTS, tmp_path)
    reasons = {(m["analysis"], m["reason"]) for m in doc["missing"]}
    assert ("relevance", "no feature cache samples") in reasons
    assert any(a == "long_tail" for a, _ in reasons) and any(a == "stationary" for a, _ in reasons)
    assert doc["written"] == [] and not any((tmp_path / outputs.ANALYSIS_DIR).iterdir())


def test_report_tables_and_figures(world):
    root, doc = world
    cfg = load_section(ReportConfig, "report", PARAMS)
    evals = {p.stem: pd.read_parquet(p) for p in sorted((root / "data/eval").glob("*.parquet"))}
    tables = {n: outputs.read_table(root, n) for n in outputs.TABLES}
    figures = {p.stem: f"analysis/{p.name}" for p in (root / outputs.FIGURES_DIR).glob("*.png")}
    inputs = ReportInputs(
        evals, doc, tables, figures, "**Data:** test", load_section(MetricsConfig, "metrics", PARAMS), True, BOOT
    )
    text = build_readme(cfg, inputs)
    assert "## Table I: Test14-hard" in text and "## Table II" in text and "**Data:** test" in text
    assert "not run: pdm_closed_reactive_hard.parquet" in text  # no PDM run in the world
    assert "analysis/example_pruning.png" in text
    assert "## Per-type scores" in text and "analysis/per_type_score.png" in text
    assert "## Intervals over scenarios and paired differences" in text and "| pluto | cafe | hard |" in text
    assert "## Failed simulations\n\nNone" in text
    evals["cafe_reactive_hard"] = evals["cafe_reactive_hard"].assign(score=0.0)
    assert build_readme(cfg, dataclasses.replace(inputs, eval_tables=evals)) != text


def test_report_lists_each_failed_simulation_with_its_error(world):
    root, doc = world
    cfg = load_section(ReportConfig, "report", PARAMS)
    evals = {p.stem: pd.read_parquet(p) for p in sorted((root / "data/eval").glob("*.parquet"))}
    t = evals["cafe_reactive_hard"].copy()
    t.loc[t.index[0], ["status", "traceback"]] = [
        "failed",
        "Traceback (most recent call last):\nRuntimeError: boom at 5",
    ]
    evals["cafe_reactive_hard"] = t
    inputs = ReportInputs(
        evals, doc, {}, {}, "**Data:** test", load_section(MetricsConfig, "metrics", PARAMS), False, BOOT
    )
    text = build_readme(cfg, inputs)
    assert "1 simulations failed; they are left out of the scores" in text
    assert (
        f"| cafe_reactive_hard | {t['scenario_type'].iloc[0]} | {t['token'].iloc[0]} | RuntimeError: boom at 5 |"
        in text
    )
