"""End to end: the whole DVC pipeline on the ``tiny`` profile, in a copy of the checkout.

Every stage in dvc.yaml runs (``dvc repro``), every declared output exists afterwards, and DVC
then reports the pipeline up to date. New stages join this test by being in dvc.yaml.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from cafe_ad.params_trace import TRACE_ENV, uncovered
from tests.notebook_checks import problems

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
pytestmark = pytest.mark.e2e
TRACE_FILE = "params_trace.jsonl"
# params that say how a stage runs, not what it writes: the outputs are the same bytes whichever
# executor runs them (tests/execution), so switching it must not rerun the pipeline
HOW_NOT_WHAT = {"executor"}


def _project_files() -> list[str]:
    out = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split("\n")
    return [f for f in out if f and (REPO / f).is_file()]


def _run(cmd: list[str], cwd: Path, **extra_env: str) -> str:
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}", **extra_env}
    env["PYTHONPATH"] = str(cwd)  # the copy's own cafe_ad, not the editable install's checkout
    for var in ("NUPLAN_DATA_ROOT", "NUPLAN_MAPS_ROOT", "NUPLAN_DB_FILES"):
        env.pop(var, None)  # the test runs on the synthetic world
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    assert proc.returncode == 0, f"{' '.join(cmd)} failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}"
    return proc.stdout


def _stage_names(repo: Path) -> set[str]:
    """Every stage of dvc.yaml, matrix items expanded (e.g. train@pluto)."""
    out = _run(["dvc", "stage", "list", "--name-only"], repo)
    return {line.strip() for line in out.splitlines() if line.strip()}


def _locked_outputs(lock: dict) -> dict[str, list[str]]:
    """stage -> the output paths dvc.lock recorded for it (matrix items resolved)."""
    return {name: [o["path"] for o in stage.get("outs", [])] for name, stage in lock.get("stages", {}).items()}


@pytest.fixture(scope="module")
def tiny_repo(tmp_path_factory) -> Path:
    dest = tmp_path_factory.mktemp("e2e") / "repo"
    for rel in _project_files():
        (dest / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / rel, dest / rel)
    shutil.rmtree(dest / "data", ignore_errors=True)
    _run(["dvc", "config", "--local", "core.no_scm", "true"], dest)  # the copy is not a git repo
    _run(["cafe-ad", "params", "--profile", "tiny"], dest)
    # every stage records what it reads of params.yaml (test_every_stage_declares_the_params_it_reads)
    _run(["dvc", "repro"], dest, **{TRACE_ENV: str(dest / TRACE_FILE)})
    return dest


def test_every_stage_runs_and_writes_its_outputs(tiny_repo):
    lock = yaml.safe_load((tiny_repo / "dvc.lock").read_text())
    outputs = _locked_outputs(lock)
    assert set(outputs) == _stage_names(tiny_repo), "a stage of dvc.yaml did not run"
    missing = [p for paths in outputs.values() for p in paths if not (tiny_repo / p).exists()]
    assert not missing, f"declared outputs not written: {missing}"
    status = _run(["dvc", "status"], tiny_repo)
    assert "changed" not in status, status


def test_every_stage_declares_the_params_it_reads(tiny_repo):
    """DVC reruns a stage only for the params it declares: whatever a stage's process reads of
    params.yaml must be covered by its ``params:`` in dvc.yaml (as dvc.lock records them)."""
    lock = yaml.safe_load((tiny_repo / "dvc.lock").read_text())["stages"]
    stage_of_cmd = {s["cmd"].removeprefix("python "): name for name, s in lock.items()}
    read: dict[str, set[str]] = {}
    for line in (tiny_repo / TRACE_FILE).read_text().splitlines():
        rec = json.loads(line)
        read.setdefault(stage_of_cmd.get(rec["argv"], rec["argv"]), set()).add(rec["key"])
    assert set(read) <= set(lock), f"reads traced from processes that are no dvc.lock stage: {set(read) - set(lock)}"
    assert {"split", "train@pluto", "evaluate@pdm_closed"} <= set(read)  # the trace did record
    gaps = {
        stage: sorted(uncovered(keys, set(lock[stage].get("params", {}).get("params.yaml", {})) | HOW_NOT_WHAT))
        for stage, keys in read.items()
    }
    gaps = {stage: keys for stage, keys in gaps.items() if keys}
    assert not gaps, f"stages that read params they do not declare in dvc.yaml: {gaps}"


def test_sql_answers_over_stage_outputs(tiny_repo):
    out = _run(["cafe-ad", "sql", "SELECT count(*) AS n FROM scenarios"], tiny_repo)
    assert "n" in out
    n = int(out.strip().split()[-1])
    assert n > 0


@pytest.mark.parametrize("name", ["relevance_quantiles", "pruning_statistics", "long_tail"])
def test_notebooks_run_on_the_pipeline_outputs(tiny_repo, name):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    nb = nbformat.read(tiny_repo / "notebooks" / f"{name}.ipynb", as_version=4)
    os.environ["CAFE_AD_ROOT"] = str(tiny_repo)
    os.environ.pop("MPLBACKEND", None)  # figures must show with Jupyter's own backend
    try:
        nbclient.NotebookClient(
            nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tiny_repo)}}
        ).execute()
    finally:
        os.environ.pop("CAFE_AD_ROOT", None)
    assert not problems(nb), problems(nb)


def test_report_rendered_the_notebooks_with_their_figures(tiny_repo):
    for name in ("relevance_quantiles", "pruning_statistics", "long_tail", "curation"):
        page = (tiny_repo / "reports/notebooks" / f"{name}.html").read_text()
        assert "data:image/png" in page and "<td" in page, name


def test_scenario_browser_in_chromium(tiny_repo, tmp_path):
    import pandas as pd

    from tests.browse import browser_checks
    from tests.browse.chromium import chromium_driver

    runs = sum(len(pd.read_parquet(p)) for p in (tiny_repo / "data/eval").glob("*.parquet"))
    driver = chromium_driver()
    try:
        assert browser_checks.index_row_count(driver, tiny_repo / "reports/browser") == runs
        before, after = browser_checks.ego_positions(driver, browser_checks.first_page_link(driver))
        assert before != after, "the slider did not move the drawn ego"
        assert browser_checks.canvas_colours(driver, tmp_path / "page.png") >= browser_checks.MIN_COLOURS
        assert not browser_checks.browser_errors(driver)
    finally:
        driver.quit()


def test_curation_writes_every_strategy_and_its_report(tiny_repo):
    """Each strategy of the tiny profile (all of them, ``hard`` with its PDM-Closed proxy) wrote its
    folder with val/test the split stage's own, and reports/curation.md shows every one."""
    import pandas as pd

    from cafe_ad import outputs
    from cafe_ad.config import load_section
    from cafe_ad.curation.config import STRATEGIES, CurateConfig
    from cafe_ad.curation.report import read_manifests

    params = tiny_repo / "params.yaml"
    cfg = load_section(CurateConfig, "curate", params)
    assert cfg.strategies == STRATEGIES
    split = pd.read_parquet(tiny_repo / outputs.SPLIT)
    held = split[split["split"] != "train"][["token", "split"]].reset_index(drop=True)
    for s in cfg.strategies:
        table = pd.read_parquet(tiny_repo / cfg.out_dir / s / outputs.CURATED_SPLIT_FILE)
        pd.testing.assert_frame_equal(table[table["split"] != "train"][["token", "split"]].reset_index(drop=True), held)
    manifests = read_manifests(tiny_repo / cfg.out_dir, cfg.strategies)
    assert list(manifests) == list(cfg.strategies)
    assert manifests["hard"].proxy.scored >= 1  # the proxy simulated on the tiny world
    text = (tiny_repo / outputs.CURATION_REPORT).read_text()
    assert all(f"| {s} | {manifests[s].size} |" in text for s in cfg.strategies)


def test_the_curated_planners_train_on_their_splits_and_reach_the_report(tiny_repo):
    """curate.runs (uniform and dedup, pluto, Test14-random): each trained on its split's tokens
    into its own root, evaluated there, and reports/curation.md pairs dedup with uniform."""
    from cafe_ad import outputs
    from cafe_ad.config import load_section
    from cafe_ad.curation.config import CurateConfig
    from cafe_ad.curation.report import NOT_YET, read_manifests

    cfg = load_section(CurateConfig, "curate", tiny_repo / "params.yaml")
    manifests = read_manifests(tiny_repo / cfg.out_dir, cfg.runs.strategies)
    for s in cfg.runs.strategies:
        root = tiny_repo / cfg.runs.root / s
        for v in cfg.runs.variants:
            report = json.loads((root / "reports" / f"{v}.json").read_text())
            assert report["curated"] == s and report["train_samples"] == manifests[s].size
        for p in cfg.runs.planners:
            for split in cfg.runs.splits:
                for obs in cfg.runs.observations:
                    assert (root / "eval" / p / outputs.eval_table_path(p, obs, split)).exists()
    text = (tiny_repo / outputs.CURATION_REPORT).read_text()
    assert NOT_YET not in text and "## Closed loop: the planners trained on each split" in text
    assert "| dedup | pluto, nonreactive, Test14-random | all |" in text  # the paired difference
    assert len(list((tiny_repo / outputs.CURATION_FIGURES_DIR).glob("*.png"))) == 2
