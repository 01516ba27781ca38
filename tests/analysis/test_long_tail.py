import numpy as np
import pytest

from cafe_ad.analysis.long_tail import gap_change, long_tail_table, per_type_scores, score_gaps
from tests.analysis.builders import TRAIN_COUNTS, eval_table, token


def _table(planner, dominant_score, rare_score, failed=()):
    # write_cache's tokens: 100 * sorted-type-index + k; sorted types: following(0), starting(1), stationary(2), s_i_t(3)
    scores = {
        token(0): dominant_score,
        token(1): dominant_score,
        token(200): dominant_score,
        token(100): rare_score,
        token(300): rare_score,
    }
    return eval_table(planner, scores, failed=failed)


def test_gap_is_dominant_minus_rare_per_variant():
    tables = {"pluto": _table("pluto", 0.9, 0.5), "cafe": _table("cafe", 0.9, 0.7)}
    t = long_tail_table(tables, TRAIN_COUNTS, ["following_lane_with_lead", "stationary"], failed_as_zero=True)
    gaps = score_gaps(t)
    assert gaps["pluto"]["gap"] == pytest.approx(0.4) and gaps["cafe"]["gap"] == pytest.approx(0.2)
    assert gap_change(gaps, "pluto", "cafe") == pytest.approx(-0.2)
    assert np.isnan(gap_change(gaps, "pluto", "apt"))
    row = t[(t.variant == "cafe") & (t.scenario_type == "starting_left_turn")].iloc[0]
    assert row.train_count == 10 and not row.dominant


def test_failed_scenarios_count_as_zero_or_are_left_out():
    t = _table("pluto", 0.8, 0.6, failed=(token(1),))
    zero = per_type_scores(t, True).set_index("scenario_type")
    left = per_type_scores(t, False).set_index("scenario_type")
    assert zero.loc["following_lane_with_lead", "score"] == pytest.approx(0.4)
    assert left.loc["following_lane_with_lead", "score"] == pytest.approx(0.8)
    assert left.loc["following_lane_with_lead", "num_scenarios"] == 1
