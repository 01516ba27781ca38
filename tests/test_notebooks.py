"""The three analysis notebooks execute top to bottom (nbclient) on small stage outputs.

The outputs are built in the test: a constructed miniature of the upstream stages
(``tests/analysis/builders.py``) and the analyze stage's own functions on it. The notebooks read
them through ``cafe_ad.db.connect()``; the end-to-end test runs the real pipeline.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from tests.analysis.test_stages import INPUTS, small_config
from tests.notebook_checks import counts, problems

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

REPO = Path(__file__).resolve().parents[1]
NOTEBOOKS = ("relevance_quantiles", "pruning_statistics", "long_tail")
TIMEOUT_S = 120  # per cell


@pytest.fixture(scope="module")
def stage_outputs(tmp_path_factory) -> Path:
    from cafe_ad.analysis.pipeline import run_analyze
    from tests.analysis.builders import write_world

    root = tmp_path_factory.mktemp("nb")
    write_world(root, variants=("pluto", "cafe"))
    shutil.copy(REPO / "params.yaml", root / "params.yaml")  # a run's root holds its params (the intervals' bootstrap)
    run_analyze(small_config(), INPUTS, root)
    return root


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_is_stored_without_outputs(name):
    nb = nbformat.read(REPO / "notebooks" / f"{name}.ipynb", as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(not c.outputs and c.execution_count is None for c in code)


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs_on_stage_outputs(name, stage_outputs, monkeypatch):
    from jupyter_client.kernelspec import NoSuchKernel

    monkeypatch.setenv("CAFE_AD_ROOT", str(stage_outputs))
    monkeypatch.delenv("MPLBACKEND", raising=False)  # figures must show with Jupyter's own backend
    nb = nbformat.read(REPO / "notebooks" / f"{name}.ipynb", as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=TIMEOUT_S, kernel_name="python3", resources={"metadata": {"path": str(stage_outputs)}}
    )
    try:
        client.execute()
    except NoSuchKernel:
        pytest.skip("no python3 Jupyter kernel is installed")
    assert not problems(nb), problems(nb)
    figures, tables = counts(nb)
    assert figures >= 1 and tables >= 1


def test_report_renders_executed_notebooks_to_html(stage_outputs, monkeypatch):
    from cafe_ad.analysis.notebooks import NotebooksConfig, render_notebooks

    monkeypatch.delenv("MPLBACKEND", raising=False)
    cfg = NotebooksConfig(names=("long_tail",), out_dir="reports/notebooks", cell_timeout_s=TIMEOUT_S, kernel="python3")
    (done,) = render_notebooks(stage_outputs, cfg, REPO / "notebooks")
    assert done.path == stage_outputs / "reports/notebooks/long_tail.html"
    page = done.path.read_text()
    assert page.count("data:image/png") == 1 and "<td" in page  # its figure and its tables
    assert done.bytes == len(page.encode("utf-8"))
