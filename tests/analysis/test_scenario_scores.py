"""A study's scenario scores: every seed's runs in one sorted table that round-trips through CSV,
and two studies paired run by run over the scenarios both ran."""

import pandas as pd
import pytest

from cafe_ad.analysis.config import BootstrapConfig
from cafe_ad.analysis.paired import INSIDE, OUTSIDE
from cafe_ad.analysis.scenario_scores import (
    SCORE_TABLE_COLUMNS,
    paired_across,
    read_scenario_scores,
    scenario_scores,
)
from tests.analysis.builders import eval_table, token

CFG = BootstrapConfig(seed=0, resamples=1000, confidence=0.95)
BASE = {token(i): s for i, s in enumerate([0.2, 0.9, 0.5, 0.0, 1.0, 0.4])}


def _study(root, runs: dict[str, pd.DataFrame]):
    (root / "data" / "eval").mkdir(parents=True)
    for stem, table in runs.items():
        table.to_parquet(root / "data" / "eval" / f"{stem}.parquet")
    return root


def test_every_seeds_runs_in_one_sorted_table_that_round_trips(tmp_path):
    first = _study(tmp_path / "s0", {"pluto_nonreactive_hard": eval_table("pluto", BASE)})
    second = _study(
        tmp_path / "s1",
        {
            "pluto_nonreactive_random": eval_table("pluto", BASE, split="random"),
            "cafe_nonreactive_random": eval_table("cafe", BASE, split="random", failed=(token(2),)),
        },
    )
    table = scenario_scores({1: second, 0: first})
    assert list(table.columns) == list(SCORE_TABLE_COLUMNS)
    assert len(table) == 3 * len(BASE)
    assert table.groupby(["seed", "planner", "split"]).size().to_dict() == {
        (0, "pluto", "hard"): 6,
        (1, "cafe", "random"): 6,
        (1, "pluto", "random"): 6,
    }
    assert list(table["seed"]) == sorted(table["seed"])  # runs in order, whatever the mapping's order
    assert (table["status"] != "ok").sum() == 1
    table.to_csv(tmp_path / "scores.csv", index=False)
    back = read_scenario_scores(tmp_path / "scores.csv")
    pd.testing.assert_frame_equal(back, table, check_dtype=False)


def test_a_file_without_the_columns_is_named(tmp_path):
    path = tmp_path / "other.csv"
    pd.DataFrame({"seed": [0], "token": ["a"]}).to_csv(path, index=False)
    with pytest.raises(ValueError, match="other.csv.*missing columns.*planner"):
        read_scenario_scores(path)


def _scores(tmp_path, name: str, compared: dict[str, float], extra: bool = False) -> pd.DataFrame:
    runs = {"pluto_nonreactive_hard": eval_table("pluto", compared)}
    if extra:  # a run the other study does not have
        runs["idm_nonreactive_hard"] = eval_table("idm", compared)
    return scenario_scores({0: _study(tmp_path / name, runs)})


def test_a_shift_is_read_outside_a_tie_inside_and_unshared_runs_are_left_out(tmp_path):
    a = _scores(tmp_path, "a", BASE, extra=True)
    shifted = {k: min(v + 0.1, 1.0) for k, v in BASE.items()}  # up by 0.1 except the 1.0
    d = paired_across(a, _scores(tmp_path, "b", shifted), True, CFG)
    assert list(d["planner"]) == ["pluto"]  # idm only in A
    row = d.iloc[0]
    assert row["difference"] == pytest.approx(100 * 0.1 * 5 / 6)
    assert row["low"] >= 0.0 and row["reading"] == OUTSIDE and row["n"] == len(BASE)
    tie = paired_across(a, _scores(tmp_path, "c", BASE), True, CFG).iloc[0]
    assert tie["difference"] == 0.0 and tie["reading"] == INSIDE


def test_pairs_only_the_scenarios_both_ran(tmp_path):
    part = {token(0): 1.0, token(1): 1.0}  # B ran two of A's six
    d = paired_across(_scores(tmp_path, "a", BASE), _scores(tmp_path, "b", part), True, CFG).iloc[0]
    assert d["n"] == 2
    assert (d["n_baseline"], d["n_compared"]) == (6, 2)  # each run's own count: a partial pairing shows
    assert d["baseline_score"] == pytest.approx(100 * (0.2 + 0.9) / 2)
    assert d["difference"] == pytest.approx(100 * ((1.0 - 0.2) + (1.0 - 0.9)) / 2)
