"""Long-tail statistics: the dominant rule (with a tie at the mean), entropy, Gini, shares."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cafe_ad.scenarios.stats import count_types, dominant_mask, entropy_bits, gini, static_share, stats_report


def test_dominant_is_strictly_above_the_mean_tie_excluded() -> None:
    # counts 6, 4, 2 -> mean 4: the type at exactly 4 is not dominant
    tc = count_types(["a"] * 6 + ["b"] * 4 + ["c"] * 2)
    assert tc.types == ("a", "b", "c") and tc.mean == 4.0
    assert tc.dominant.tolist() == [True, False, False]


def test_all_equal_counts_have_no_dominant_type() -> None:
    assert not dominant_mask(np.array([3, 3, 3])).any()


def test_sorted_by_count_then_name() -> None:
    assert count_types(["b", "a", "c", "c"]).types == ("c", "a", "b")


def test_entropy_and_gini_extremes() -> None:
    assert entropy_bits(np.array([5, 5, 5, 5])) == pytest.approx(2.0)
    assert gini(np.array([5, 5, 5, 5])) == pytest.approx(0.0)
    assert gini(np.array([0, 0, 0, 8])) == pytest.approx(3 / 4)
    assert entropy_bits(np.array([7])) == 0.0


@given(st.lists(st.integers(1, 1000), min_size=1, max_size=40))
def test_gini_and_entropy_bounds(counts: list[int]) -> None:
    c = np.array(counts)
    assert 0.0 <= gini(c) < 1.0 + 1e-12
    assert -1e-12 <= entropy_bits(c) <= np.log2(len(c)) + 1e-9


def test_report_counts_shares_and_static_share() -> None:
    tc = count_types(["stationary"] * 3 + ["changing_lane"])
    rep = stats_report(
        tc, ["stationary"], num_tokens=3, logs_read=2, skipped=[("x.db", "bad header")], scenarios_digest="ab"
    )
    assert rep["counts"] == {"stationary": 3, "changing_lane": 1}
    assert sum(rep["shares"].values()) == pytest.approx(1.0)
    assert rep["static_share"] == static_share(tc, ["stationary"]) == 0.75
    assert rep["dominant_types"] == ["stationary"]
    assert rep["logs_skipped"] == 1 and rep["skipped_logs"][0]["log"] == "x.db"
    assert rep["scenarios_digest"] == "ab"
