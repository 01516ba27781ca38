"""run_tasks on both engines: order, retries, the ledger, dead workers, the failure share."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from cafe_ad.execution import LEDGER_FILE, TaskFailuresError, run_tasks
from tests.execution import tasks

ENGINES = ["in_process", "pool", "ray"]
REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(params=ENGINES)
def engine(request, local_cfg):
    """(executor config, workers) of each engine; the Ray fixture only for the Ray case."""
    if request.param == "ray":
        return request.getfixturevalue("ray_cfg"), 2
    return local_cfg, 1 if request.param == "in_process" else 2


def test_results_come_back_in_input_order(engine):
    cfg, workers = engine
    out = run_tasks(tasks.square, range(7), cfg, workers, "squares", progress=False)
    assert out.results == [x * x for x in range(7)] and out.failures == []
    seen = []
    run_tasks(
        tasks.scaled, [3, 1, 2], cfg, workers, "scaled", context=10, on_result=lambda i, r, f: seen.append((i, r, f))
    )
    assert seen == [(0, 30, None), (1, 10, None), (2, 20, None)]


def test_a_raising_task_is_retried_then_ledgered_and_skipped(engine, tmp_path):
    cfg, workers = engine
    cfg = replace(cfg, max_retries=2, max_failure_share=0.5)
    ledger = tmp_path / "out" / LEDGER_FILE
    out = run_tasks(
        tasks.fail_on_three, range(5), cfg, workers, "flaky", context=str(tmp_path), ledger=ledger, progress=False
    )
    assert out.results == [0, 1, 2, None, 4]
    assert tasks.attempts(str(tmp_path), 3) == 3 and tasks.attempts(str(tmp_path), 2) == 1
    doc = json.loads(ledger.read_text())
    assert doc["tasks"] == 5 and doc["failed"] == 1
    (f,) = doc["failures"]
    assert (f["key"], f["error_type"], f["attempts"]) == ("3", "ValueError", 3)
    assert f["message"] == "input 3 is bad" and "fail_on_three" in f["traceback"]
    run_tasks(tasks.square, range(5), cfg, workers, "flaky", ledger=ledger, progress=False)
    assert not ledger.exists()  # a clean rerun clears the stale ledger


def test_above_the_failure_share_the_run_fails_naming_the_input(engine, tmp_path):
    cfg, workers = engine
    cfg = replace(cfg, max_retries=0, max_failure_share=0.1)
    ledger = tmp_path / LEDGER_FILE
    keys = [f"log-{x}" for x in range(5)]
    with pytest.raises(TaskFailuresError, match=r"1 of 5 task\(s\) failed.*log-3"):
        run_tasks(tasks.fail_on_three, range(5), cfg, workers, "flaky", context=str(tmp_path), keys=keys, ledger=ledger)
    assert json.loads(ledger.read_text())["failures"][0]["key"] == "log-3"  # written before the error


@pytest.mark.parametrize("kind", ["pool", "ray"])
def test_a_killed_worker_is_retried(kind, local_cfg, request, tmp_path):
    cfg = request.getfixturevalue("ray_cfg") if kind == "ray" else local_cfg
    cfg = replace(cfg, max_retries=1, max_failure_share=0.0)
    out = run_tasks(tasks.die_once, range(4), cfg, 2, "mortal", context=str(tmp_path), progress=False)
    assert (tmp_path / "died-1").exists()  # it did die once
    assert out.results == [100, 101, 102, 103] and out.failures == []


def test_a_worker_killed_on_every_try_is_ledgered(local_cfg, tmp_path):
    cfg = replace(local_cfg, max_retries=0, max_failure_share=1.0)
    out = run_tasks(tasks.die_once, [0, 1], cfg, 2, "mortal", context=str(tmp_path), progress=False)
    assert out.results == [100, None] and out.failures[0].error_type == "WorkerDied"


def test_local_never_imports_ray():
    code = (
        "import sys; from cafe_ad.execution import load_executor_config, run_tasks; "
        "from tests.execution.tasks import square; "
        "assert run_tasks(square, range(3), load_executor_config(), 2, 'sq', progress=False).results == [0, 1, 4]; "
        "assert 'ray' not in sys.modules, 'ray imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=REPO)
