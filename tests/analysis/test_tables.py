from pathlib import Path

import pytest

from cafe_ad.analysis.config import TableRow
from cafe_ad.analysis.tables import NOT_RUN, TABLE1_COLUMNS, TABLE2_COLUMNS, build_table, markdown_table
from cafe_ad.config import load_section
from cafe_ad.sim.metrics.config import MetricsConfig
from tests.analysis.builders import eval_table, token

PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"
ROWS = (TableRow("PDM", "pdm_closed"), TableRow("CAFE", "cafe"))


@pytest.fixture(scope="module")
def mcfg():
    return load_section(MetricsConfig, "metrics", PARAMS)


def _tables():
    out = {}
    for planner, base in (("pdm_closed", 0.8), ("cafe", 0.6)):
        for obs, shift in (("nonreactive", 0.0), ("reactive", -0.1)):
            t = eval_table(planner, {token(i): base + shift for i in range(4)}, observation=obs)
            out[f"{planner}_{obs}_hard"] = t
    return out


def test_table_values_and_change_of_one_row(mcfg):
    tables = _tables()
    lines = build_table(ROWS, TABLE1_COLUMNS, "hard", tables, mcfg, True, "reactive")
    assert lines[0].cells[0] == pytest.approx(70.0) and lines[0].cells[-2] == pytest.approx(80.0)
    assert lines[0].cells[-1] is None and "open_loop_hard.parquet missing" in lines[0].notes  # no OLS run
    assert lines[1].cells[1] == pytest.approx(100.0)  # collisions all 1
    t = tables["cafe_reactive_hard"].copy()
    t.loc[0, "no_ego_at_fault_collisions"] = 0.0
    t.loc[0, "score"] = 0.0
    changed = build_table(ROWS, TABLE1_COLUMNS, "hard", {**tables, "cafe_reactive_hard": t}, mcfg, True, "reactive")
    assert changed[0] == lines[0]
    assert changed[1].cells[1] == pytest.approx(75.0) and changed[1].cells[0] < lines[1].cells[0]
    assert markdown_table(changed, TABLE1_COLUMNS) != markdown_table(lines, TABLE1_COLUMNS)


def test_missing_runs_are_not_run_with_the_reason(mcfg):
    tables = _tables()
    del tables["cafe_nonreactive_hard"]
    lines = build_table(ROWS, TABLE2_COLUMNS, "hard", tables, mcfg, True, "reactive")
    assert lines[1].cells[-1] is None and lines[1].cells[0] is not None
    assert "cafe_nonreactive_hard.parquet missing" in lines[1].notes
    md = markdown_table(lines, TABLE2_COLUMNS)
    assert NOT_RUN in md.splitlines()[-1]
    none = build_table(ROWS, TABLE2_COLUMNS, "random", tables, mcfg, True, "reactive")
    assert all(c is None for line in none for c in line.cells)


def test_table1_ols_column_reads_the_open_loop_run(mcfg):
    tables = _tables()
    tables["pdm_closed_open_loop_hard"] = eval_table(
        "pdm_closed", {token(i): 0.4 for i in range(4)}, observation="open_loop"
    )
    assert TABLE1_COLUMNS[-1].header == "OLS"
    lines = build_table(ROWS, TABLE1_COLUMNS, "hard", tables, mcfg, True, "reactive")
    assert lines[0].cells[-1] == pytest.approx(40.0) and "open_loop: 4 scenarios" in lines[0].notes
    assert lines[1].cells[-1] is None  # cafe has no open-loop run
