"""End to end: the whole DVC pipeline on the ``tiny`` profile, in a copy of the checkout.

Every stage in dvc.yaml runs (``dvc repro``), every declared output exists afterwards, and DVC
then reports the pipeline up to date. New stages join this test by being in dvc.yaml.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
pytestmark = pytest.mark.e2e


def _project_files() -> list[str]:
    out = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard"],
        cwd=REPO, capture_output=True, text=True, check=True,
    ).stdout.split("\n")
    return [f for f in out if f and (REPO / f).is_file()]


def _run(cmd: list[str], cwd: Path) -> str:
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}"}
    for var in ("NUPLAN_DATA_ROOT", "NUPLAN_MAPS_ROOT", "NUPLAN_DB_FILES"):
        env.pop(var, None)  # the test runs on the synthetic world
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    assert proc.returncode == 0, f"{' '.join(cmd)} failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}"
    return proc.stdout


def _declared_outputs(dvc_yaml: dict) -> list[str]:
    paths = []
    for stage in dvc_yaml.get("stages", {}).values():
        for key in ("outs", "metrics", "plots"):
            for item in stage.get(key, []):
                paths.append(next(iter(item)) if isinstance(item, dict) else item)
    return paths


@pytest.fixture(scope="module")
def tiny_repo(tmp_path_factory) -> Path:
    dest = tmp_path_factory.mktemp("e2e") / "repo"
    for rel in _project_files():
        (dest / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / rel, dest / rel)
    shutil.rmtree(dest / "data", ignore_errors=True)
    _run(["dvc", "config", "--local", "core.no_scm", "true"], dest)  # the copy is not a git repo
    _run(["cafe-ad", "params", "--profile", "tiny"], dest)
    _run(["dvc", "repro"], dest)
    return dest


def test_every_stage_runs_and_writes_its_outputs(tiny_repo):
    dvc_yaml = yaml.safe_load((tiny_repo / "dvc.yaml").read_text())
    missing = [p for p in _declared_outputs(dvc_yaml) if not (tiny_repo / p).exists()]
    assert not missing, f"declared outputs not written: {missing}"
    status = _run(["dvc", "status"], tiny_repo)
    assert "changed" not in status, status


def test_sql_answers_over_stage_outputs(tiny_repo):
    out = _run(["cafe-ad", "sql", "SELECT count(*) AS n FROM scenarios"], tiny_repo)
    assert "n" in out
    n = int(out.strip().split()[-1])
    assert n > 0
