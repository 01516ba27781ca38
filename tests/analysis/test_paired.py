"""Intervals over scenarios and paired differences for the report: the estimate is the table's
score, a constant shift is read as outside the noise, a tie as inside, and pairs use only the
scenarios both planners ran."""

import numpy as np
import pandas as pd
import pytest

from cafe_ad.analysis.config import BootstrapConfig
from cafe_ad.analysis.paired import INSIDE, OUTSIDE, paired_differences, score_intervals
from tests.analysis.builders import eval_table, token

CFG = BootstrapConfig(seed=0, resamples=1000, confidence=0.95)
BASE = {token(i): s for i, s in enumerate([0.2, 0.9, 0.5, 0.0, 1.0, 0.4])}


def _tables(compared: dict[str, float]) -> dict[str, object]:
    return {
        "pluto_nonreactive_hard": eval_table("pluto", BASE),
        "cafe_nonreactive_hard": eval_table("cafe", compared),
    }


def test_score_interval_is_the_mean_score_with_bounds_around_it():
    t = score_intervals(_tables(BASE), [("PLUTO", "pluto"), ("IDM", "idm")], ["hard"], ["nonreactive"], True, CFG)
    assert list(t["planner"]) == ["PLUTO"]  # no idm run: no row, never a number
    row = t.iloc[0]
    assert row["estimate"] == pytest.approx(100 * np.mean(list(BASE.values())))
    assert row["low"] <= row["estimate"] <= row["high"] and row["n"] == len(BASE)


def test_a_constant_shift_is_outside_and_a_tie_inside():
    shifted = {k: min(v + 0.1, 1.0) if v < 1.0 else v for k, v in BASE.items()}  # up by 0.1 except the 1.0
    d = paired_differences(_tables(shifted), [("pluto", "cafe")], ["hard"], ["nonreactive"], True, CFG).iloc[0]
    assert d["difference"] == pytest.approx(100 * 0.1 * 5 / 6)
    assert d["low"] >= 0.0 and d["reading"] == OUTSIDE
    tie = paired_differences(_tables(BASE), [("pluto", "cafe")], ["hard"], ["nonreactive"], True, CFG).iloc[0]
    assert tie["difference"] == 0.0 and tie["low"] == tie["high"] == 0.0 and tie["reading"] == INSIDE


def test_pairs_use_the_shared_scenarios_and_skip_missing_runs():
    part = {token(0): 1.0, token(1): 1.0}
    d = paired_differences(
        _tables(part), [("pluto", "cafe"), ("pluto", "apt")], ["hard", "random"], ["nonreactive"], True, CFG
    )
    assert len(d) == 1 and d.iloc[0]["n"] == 2
    assert d.iloc[0]["baseline_score"] == pytest.approx(100 * (0.2 + 0.9) / 2)
    again = paired_differences(_tables(part), [("pluto", "cafe")], ["hard"], ["nonreactive"], True, CFG)
    assert again.equals(d)


def test_seed_differences_pair_each_seed_and_average_the_scenarios_over_seeds():
    from cafe_ad.analysis.paired import SEED_MEAN, seed_differences

    up = {k: min(v + 0.1, 1.0) for k, v in BASE.items()}  # seed 0: cafe above on 5 of 6
    down = {k: max(v - 0.1, 0.0) for k, v in BASE.items()}  # seed 1: cafe below on 5 of 6
    runs = {
        0: (eval_table("pluto", BASE), eval_table("cafe", up)),
        1: (eval_table("pluto", BASE), eval_table("cafe", down)),
    }
    d = seed_differences(runs, True, CFG)
    assert list(d["seed"]) == [0, 1, SEED_MEAN]
    assert d.iloc[0]["reading"] == OUTSIDE and d.iloc[0]["difference"] > 0
    assert d.iloc[1]["reading"] == OUTSIDE and d.iloc[1]["difference"] < 0
    mean = {k: (up[k] + down[k]) / 2 for k in BASE}
    assert d.iloc[2]["compared_score"] == pytest.approx(100 * np.mean(list(mean.values())))
    assert d.iloc[2]["difference"] == pytest.approx(d.iloc[:2]["difference"].mean())
    # a seed whose runs hold fewer scenarios: the seed-averaged row keeps those every seed ran
    part = {token(0): 0.5, token(1): 0.5}
    runs[2] = (eval_table("pluto", part), eval_table("cafe", part))
    assert seed_differences(runs, True, CFG).iloc[-1]["n"] == 2
    assert seed_differences({}, True, CFG).empty


def test_a_token_in_the_split_under_two_types_pairs_per_type():
    """A token tagged with two challenge types is two scenarios of a mined split (mine.all_tags):
    each pairs with the same (token, type) of the other planner."""
    base, comp = eval_table("pluto", BASE), eval_table("cafe", BASE)
    twin = base.iloc[[0]].assign(scenario_type="another_type", score=0.0)
    base = pd.concat([base, twin], ignore_index=True)
    comp = pd.concat([comp, twin.assign(planner="cafe", score=1.0)], ignore_index=True)
    tables = {"pluto_nonreactive_hard": base, "cafe_nonreactive_hard": comp}
    d = paired_differences(tables, [("pluto", "cafe")], ["hard"], ["nonreactive"], True, CFG).iloc[0]
    assert d["n"] == len(BASE) + 1 and d["difference"] == pytest.approx(100 / (len(BASE) + 1))


def test_a_run_interval_does_not_depend_on_the_other_runs_of_its_table():
    """Each interval draws from its own generator (keyed_rng): adding a run, or listing the runs in
    another order, leaves every other row as it was."""
    other = {token(i): s for i, s in enumerate([1.0, 0.0, 0.3, 0.7, 0.1, 0.6])}
    alone = score_intervals(_tables(BASE), [("PLUTO", "pluto")], ["hard"], ["nonreactive"], True, CFG)
    both = score_intervals(_tables(other), [("CAFE", "cafe"), ("PLUTO", "pluto")], ["hard"], ["nonreactive"], True, CFG)
    assert both[both["planner"] == "PLUTO"].reset_index(drop=True).equals(alone)
    d1 = paired_differences(_tables(other), [("pluto", "cafe")], ["hard"], ["nonreactive"], True, CFG)
    d2 = paired_differences(
        _tables(other), [("cafe", "pluto"), ("pluto", "cafe")], ["hard"], ["nonreactive"], True, CFG
    )
    assert d2.iloc[1].equals(d1.iloc[0])
