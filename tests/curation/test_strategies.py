"""The strategies on constructed metadata: caps, balancing laws, exact de-duplication, seeds."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from cafe_ad.curation import strategies
from cafe_ad.curation.config import DedupConfig, HardConfig

DEDUP = DedupConfig(window_s=5.0, max_displacement_diff_m=1.0, max_speed_diff_mps=0.5, max_agent_count_diff=1)
# (type, rows): a long tail
TAIL = {"stationary": 600, "following_lane": 300, "turn_left": 60, "near_cone": 30, "crosswalk": 10}


def pool_of(counts: dict[str, int], seed: int = 0) -> pd.DataFrame:
    """Rows of many logs, 20 s apart (no near-duplicates), descriptors drawn at random."""
    rng = np.random.default_rng(seed)
    labels = np.concatenate([[t] * n for t, n in counts.items()])
    n = len(labels)
    return pd.DataFrame(
        {
            "token": [f"{i:016x}" for i in range(n)],
            "log_name": [f"log{i % 7}" for i in range(n)],
            "map_name": "m",
            "timestamp_us": (np.arange(n) // 7) * 20_000_000,
            "scenario_type": labels,
            "future_displacement_m": rng.uniform(0, 60, n),
            "ego_speed_mps": rng.uniform(0, 12, n),
            "num_vehicles": rng.integers(0, 20, n),
            "num_pedestrians": rng.integers(0, 5, n),
            "num_cyclists": np.zeros(n, int),
        }
    )


def _counts(pool: pd.DataFrame, mask: np.ndarray) -> pd.Series:
    return pool.loc[mask, "scenario_type"].value_counts()


def test_type_cap_never_exceeds_the_cap_and_fills_to_size():
    pool = pool_of(TAIL)
    for cap, size in [(50, 150), (50, 10_000), (5, 20)]:
        mask = strategies.type_cap(pool, size, cap, np.random.default_rng(1))
        counts = _counts(pool, mask)
        assert counts.max() <= cap
        assert mask.sum() == min(size, sum(min(cap, n) for n in TAIL.values()))


def test_balanced_quotas_water_fill_and_sum_to_size():
    counts = np.array([600, 300, 60, 30, 10])
    # alpha 1: 40 each would do, but 30 and 10 are all there is; the 160 left go 53.3 each to
    # the three others (the first gets the remainder row)
    assert strategies.balanced_quotas(counts, 200, 1.0).tolist() == [54, 53, 53, 30, 10]
    q0 = strategies.balanced_quotas(counts, 200, 0.0)
    np.testing.assert_allclose(q0, counts * 200 / counts.sum(), atol=1.0)  # proportional allocation
    assert strategies.balanced_quotas(counts, 5000, 0.5).tolist() == counts.tolist()  # more than there is
    for size in (0, 1, 57, 200, 999, 5000):
        for alpha in (0.0, 0.3, 1.0):
            q = strategies.balanced_quotas(counts, size, alpha)
            assert q.sum() == min(size, counts.sum()) and (q <= counts).all() and (q >= 0).all()


def test_balanced_alpha_one_gives_equal_expected_counts_per_type():
    """Every type has more rows than size / types: equal counts exactly (+-1 of rounding)."""
    pool = pool_of({"a": 900, "b": 300, "c": 120, "d": 100})
    counts = _counts(pool, strategies.balanced(pool, 200, 1.0, np.random.default_rng(3)))
    assert counts.sum() == 200 and counts.max() - counts.min() <= 1


def test_balanced_alpha_zero_is_the_uniform_law():
    """Each row's inclusion frequency over 400 seeded draws is size / N within 5 binomial
    standard deviations, for every row of the rare and the common type alike."""
    pool = pool_of({"a": 90, "b": 10})
    draws, size = 400, 25
    hits = np.zeros(len(pool))
    for seed in range(draws):
        hits += strategies.balanced(pool, size, 0.0, np.random.default_rng(seed))
    p = size / len(pool)
    sd = np.sqrt(draws * p * (1 - p))
    assert np.abs(hits - draws * p).max() < 5 * sd
    uni = np.zeros(len(pool))
    for seed in range(draws):
        uni += strategies.uniform(pool, size, np.random.default_rng(10_000 + seed))
    assert abs(hits[pool["scenario_type"] == "b"].mean() - uni[pool["scenario_type"] == "b"].mean()) < 3 * sd


def test_dedup_removes_exactly_the_constructed_near_duplicates():
    pool = pool_of({"stationary": 40, "following_lane": 40}, seed=5)
    base = pool.iloc[[0, 1, 2]].copy()
    # near-duplicates of row 0: 2 s and 4 s later, same log / label, descriptors within tolerance
    dups = pd.concat([base.iloc[[0]]] * 2, ignore_index=True)
    dups["token"] = ["d0" + "0" * 14, "d1" + "0" * 14]
    dups["timestamp_us"] = base.iloc[0]["timestamp_us"] + np.array([2_000_000, 4_000_000])
    dups["future_displacement_m"] += [0.5, -0.9]
    dups["ego_speed_mps"] += [0.2, -0.4]
    dups["num_vehicles"] += [1, 0]
    # not duplicates of row 1: too late, another label, too different a speed, another log
    near = pd.concat([base.iloc[[1]]] * 4, ignore_index=True)
    near["token"] = [f"e{i}" + "0" * 14 for i in range(4)]
    near["timestamp_us"] = base.iloc[1]["timestamp_us"] + np.array([6_000_000, 1_000_000, 1_000_000, 1_000_000])
    near.loc[1, "scenario_type"] = "other_type"
    near.loc[2, "ego_speed_mps"] += 2.0
    near.loc[3, "log_name"] = "another_log"
    table = pd.concat([pool, dups, near], ignore_index=True)
    removed = set(table.loc[strategies.near_duplicates(table, DEDUP), "token"])
    assert removed == set(dups["token"])
    kept = strategies.dedup(table, None, DEDUP, np.random.default_rng(0))
    assert kept.sum() == len(table) - 2


def test_dedup_keeps_one_row_per_window_of_a_long_stationary_episode():
    n = 100  # 50 s of stationary frames, 0.5 s apart, identical descriptors
    table = pd.DataFrame(
        {
            "token": [f"{i:016x}" for i in range(n)],
            "log_name": "l",
            "map_name": "m",
            "timestamp_us": np.arange(n) * 500_000,
            "scenario_type": "stationary",
            "future_displacement_m": 0.0,
            "ego_speed_mps": 0.0,
            "num_vehicles": 3,
            "num_pedestrians": 0,
            "num_cyclists": 0,
        }
    )
    kept = table.loc[~strategies.near_duplicates(table, DEDUP), "timestamp_us"].to_numpy()
    np.testing.assert_array_equal(kept, np.arange(0, 50_000_000, 5_500_000))


def test_hard_over_samples_the_hard_rows():
    pool = pool_of({"a": 500, "b": 500})
    score = np.where(np.arange(1000) < 100, 0.2, 0.9)  # the first 100 are hard
    score[900:] = np.nan  # not scored
    cfg = HardConfig(
        hard_below=0.5, weight=4.0, proxy_pool=900, planner="pdm_closed", observation="nonreactive", workers=1
    )
    mask = strategies.hard(pool, 200, score, cfg, np.random.default_rng(0))
    assert mask.sum() == 200
    # with weight 4 a hard row is ~4x as likely: 100 hard of 1000 rows -> about 2x their 10% share
    assert mask[:100].sum() > 2 * 0.10 * 200
    assert strategies.hard(pool, None, score, cfg, np.random.default_rng(0)).all()


@pytest.mark.parametrize("name", ["uniform", "type_cap", "balanced", "dedup", "hard"])
def test_a_seed_gives_the_same_split(name):
    pool = pool_of(TAIL)
    score = np.linspace(0, 1, len(pool))
    run = {
        "uniform": lambda r: strategies.uniform(pool, 100, r),
        "type_cap": lambda r: strategies.type_cap(pool, 100, 30, r),
        "balanced": lambda r: strategies.balanced(pool, 100, 0.5, r),
        "dedup": lambda r: strategies.dedup(pool, 100, DEDUP, r),
        "hard": lambda r: strategies.hard(
            pool, 100, score, HardConfig(0.3, 3.0, 10, "pdm_closed", "nonreactive", 1), r
        ),
    }[name]
    a, b, c = (run(np.random.default_rng(s)) for s in (7, 7, 8))
    np.testing.assert_array_equal(a, b)
    assert a.sum() == 100 and (a != c).any()
