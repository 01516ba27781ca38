"""Test14 mining: candidates (all tags, timestamp thinning), K lowest per type, short types
reported, deterministic seeded draws."""

from __future__ import annotations

import numpy as np
import pandas as pd
from hypothesis import given, settings
from hypothesis import strategies as st

from cafe_ad.sim.mining import (
    CHALLENGE_TYPES,
    MineConfig,
    candidates,
    hardest,
    random_split,
    sample_pool,
    short_types,
    stationary_split,
    thin_by_timestamp,
    type_counts,
)

S = 1_000_000  # µs per s


def _cfg(n=5, k=2, seed=0, all_tags=False, threshold=None, still=2):
    return MineConfig(
        pool_split="test",
        types=("a", "b", "c"),
        all_tags=all_tags,
        timestamp_threshold_s=threshold,
        pool_per_type=n,
        keep_per_type=k,
        stationary_per_type=still,
        planner="pdm_closed",
        observation="nonreactive",
        seed=seed,
        workers=1,
    )


def _split(counts=None):
    counts = counts or {"a": 8, "b": 1, "c": 4}
    rows = [(f"{t}{i:03d}", "log", t, "test", i * 20 * S) for t, n in counts.items() for i in range(n)]
    rows += [("zz_train", "log", "a", "train", 0)]
    return pd.DataFrame(rows, columns=["token", "log_name", "scenario_type", "split", "timestamp_us"])


def test_hard_split_is_k_lowest_per_type():
    scored = pd.DataFrame(
        {
            "token": ["a1", "a2", "a3", "b1", "b2", "c1"],
            "scenario_type": list("aaabbc"),
            "score": [0.9, 0.1, np.nan, 0.5, 0.4, 1.0],
        }
    )
    hard = hardest(scored, 2)
    assert hard.groupby("scenario_type")["token"].apply(list).to_dict() == {
        "a": ["a2", "a3"],
        "b": ["b1", "b2"],
        "c": ["c1"],
    }  # NaN (failed) counts as 0


def test_pool_and_short_types():
    cfg = _cfg()
    pool = sample_pool(candidates(_split(), None, cfg), cfg)
    assert pool.groupby("scenario_type").size().to_dict() == {"a": 5, "b": 1, "c": 4}
    assert "zz_train" not in set(pool["token"])
    assert short_types(pool, cfg.types, cfg.pool_per_type) == {"b": 1, "c": 4}
    assert short_types(pool, ("a", "missing"), 2) == {"missing": 0}
    assert type_counts(pool, ("a", "missing")) == {"a": 5, "missing": 0}


def test_random_split_is_deterministic_and_seeded():
    cands = candidates(_split(), None, _cfg())
    a, b = random_split(cands, _cfg(seed=3)), random_split(cands, _cfg(seed=3))
    pd.testing.assert_frame_equal(a, b)
    others = [set(random_split(cands, _cfg(seed=s))["token"]) for s in range(6)]
    assert len({frozenset(o) for o in others}) > 1
    assert a.groupby("scenario_type").size().to_dict() == {"a": 2, "b": 1, "c": 2}


def test_all_tags_counts_a_token_for_each_of_its_types():
    split = _split({"a": 2})
    tags = pd.DataFrame({"token": ["a000", "a000", "a001", "zz_train"], "scenario_type": ["a", "c", "x", "c"]})
    only_max = candidates(split, None, _cfg())
    every = candidates(split, tags, _cfg(all_tags=True))
    assert sorted(zip(only_max.scenario_type, only_max.token)) == [("a", "a000"), ("a", "a001")]
    # a001's only tag is not mined; the train token's tag is not in the pool split
    assert sorted(zip(every.scenario_type, every.token)) == [("a", "a000"), ("c", "a000")]


def test_timestamp_threshold_keeps_earliest_then_spaced():
    ts = np.array([0.0, 5.0, 14.9, 15.0, 29.0, 31.0]) * S
    t = pd.DataFrame(
        {
            "token": [f"t{i}" for i in range(6)],
            "log_name": "L",
            "scenario_type": "a",
            "timestamp_us": ts.astype(np.int64),
        }
    )
    kept = thin_by_timestamp(pd.concat([t, t.assign(log_name="M", token=t.token + "m")]), 15.0)
    assert sorted(kept[kept.log_name == "L"].token) == ["t0", "t3", "t5"]  # 0, 15, 31 (29 - 15 < 15)
    assert len(kept) == 6  # the other log is thinned on its own


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(0, 120), min_size=1, max_size=30), st.floats(0.5, 30.0))
def test_thinned_scenarios_are_spaced_and_earliest_kept(seconds, threshold):
    t = pd.DataFrame(
        {
            "token": [f"t{i:03d}" for i in range(len(seconds))],
            "log_name": "L",
            "scenario_type": "a",
            "timestamp_us": np.array(seconds, np.int64) * S,
        }
    )
    kept = np.sort(thin_by_timestamp(t, threshold)["timestamp_us"].to_numpy())
    assert kept[0] == min(seconds) * S
    assert np.all(np.diff(kept) >= threshold * S)
    # maximal: every dropped scenario is within the threshold after some kept one
    for s in np.array(seconds) * S:
        assert np.any((s >= kept) & (s - kept < threshold * S)) or s in kept


def test_fourteen_challenge_types():
    assert len(set(CHALLENGE_TYPES)) == 14


def test_stationary_split_keeps_static_types_whose_expert_moves():
    split = _split({"a": 3, "s": 4, "t": 1})
    tags = split[["token", "scenario_type"]].copy()
    tags["expert_moves"] = [True, True, True, True, False, True, True, True, False]  # s001 stays put
    tags = pd.concat([tags, pd.DataFrame({"token": ["a000"], "scenario_type": ["t"], "expert_moves": [True]})])
    still = stationary_split(split, tags, ("s", "t"), _cfg(still=2))
    assert set(still["scenario_type"]) == {"s", "t"}  # a is not static; the train token is not in the pool
    assert still.groupby("scenario_type").size().to_dict() == {"s": 2, "t": 2}  # t000 and a000 (tagged t)
    assert "s001" not in set(still["token"]) and "zz_train" not in set(still["token"])
    pd.testing.assert_frame_equal(still, stationary_split(split, tags, ("s", "t"), _cfg(still=2)))
    assert stationary_split(split, tags, ("s", "t"), _cfg(still=0)).empty
