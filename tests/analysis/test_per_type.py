"""Per-type Test14 scores: every challenge type gets a row, the estimate is the type's mean, the
interval is over the type's scenarios, and absent types are said to be absent."""

import numpy as np
import pytest

from cafe_ad.analysis.config import BootstrapConfig
from cafe_ad.analysis.per_type import COLUMNS, absent_types, per_type_table
from tests.analysis.builders import eval_table, token

CFG = BootstrapConfig(seed=0, resamples=500, confidence=0.95)
TYPES = ["following_lane_with_lead", "starting_left_turn", "stopping_with_lead"]  # the last has no scenario


def _tables(failed=()):
    # sorted test types: following(0), starting(1), stationary(2), s_i_t(3): token 100 * index + k
    pluto = eval_table("pluto", {token(0): 0.2, token(1): 0.6, token(100): 1.0, token(200): 0.5}, failed=failed)
    cafe = eval_table("cafe", {token(0): 0.4, token(1): 0.4, token(100): 0.0, token(200): 0.5})
    return {("PLUTO", "hard"): pluto, ("CAFE-AD", "hard"): cafe, ("PLUTO", "random"): pluto}


def test_every_planner_split_and_type_has_a_row():
    t = per_type_table(_tables(), TYPES, failed_as_zero=True, cfg=CFG)
    assert list(t.columns) == COLUMNS
    assert len(t) == 3 * len(TYPES)  # (planner, split) pairs x types; stationary is not a listed type
    row = t.set_index(["planner", "split", "scenario_type"])
    assert row.loc[("PLUTO", "hard", "following_lane_with_lead"), "estimate"] == pytest.approx(0.4)
    assert row.loc[("PLUTO", "hard", "following_lane_with_lead"), "n"] == 2
    assert row.loc[("CAFE-AD", "hard", "starting_left_turn"), "estimate"] == 0.0
    lo, est, hi = row.loc[("PLUTO", "hard", "following_lane_with_lead"), ["low", "estimate", "high"]]
    assert 0.2 <= lo <= est <= hi <= 0.6
    one = row.loc[("PLUTO", "hard", "starting_left_turn")]  # one scenario: the interval is that score
    assert one["n"] == 1 and one["low"] == one["high"] == one["estimate"] == 1.0
    absent = row.loc[("PLUTO", "hard", "stopping_with_lead")]
    assert absent["n"] == 0 and np.isnan(absent["estimate"]) and np.isnan(absent["low"])


def test_failed_scenarios_count_as_the_evaluate_stage_counts_them():
    zero = per_type_table(_tables(failed=(token(1),)), TYPES, True, CFG).set_index(
        ["planner", "split", "scenario_type"]
    )
    left = per_type_table(_tables(failed=(token(1),)), TYPES, False, CFG).set_index(
        ["planner", "split", "scenario_type"]
    )
    key = ("PLUTO", "hard", "following_lane_with_lead")
    assert zero.loc[key, "estimate"] == pytest.approx(0.1) and zero.loc[key, "n"] == 2
    assert left.loc[key, "estimate"] == pytest.approx(0.2) and left.loc[key, "n"] == 1


def test_same_seed_same_intervals_and_absent_types_per_split():
    a = per_type_table(_tables(), TYPES, True, CFG)
    b = per_type_table(_tables(), TYPES, True, CFG)
    assert a.equals(b)
    assert absent_types(a) == {"hard": ["stopping_with_lead"], "random": ["stopping_with_lead"]}
