"""Test14 mining: K lowest per type, short types reported, deterministic random split."""

from __future__ import annotations

import numpy as np
import pandas as pd

from cafe_ad.sim.mining import CHALLENGE_TYPES, MineConfig, hardest, random_split, sample_pool, short_types


def _cfg(n=5, k=2, seed=0):
    return MineConfig("test", ("a", "b", "c"), n, k, "pdm_closed", "nonreactive", seed, 1)


def _split(counts={"a": 8, "b": 1, "c": 4}):
    rows = [(f"{t}{i:03d}", "log", t, "test") for t, n in counts.items() for i in range(n)]
    rows += [("zz_train", "log", "a", "train")]
    return pd.DataFrame(rows, columns=["token", "log_name", "scenario_type", "split"])


def test_hard_split_is_k_lowest_per_type():
    scored = pd.DataFrame({"token": ["a1", "a2", "a3", "b1", "b2", "c1"], "scenario_type": list("aaabbc"),
                           "score": [0.9, 0.1, np.nan, 0.5, 0.4, 1.0]})
    hard = hardest(scored, 2)
    assert hard.groupby("scenario_type")["token"].apply(list).to_dict() == \
        {"a": ["a2", "a3"], "b": ["b1", "b2"], "c": ["c1"]}  # NaN (failed) counts as 0


def test_pool_and_short_types():
    cfg = _cfg()
    pool = sample_pool(_split(), cfg)
    assert pool.groupby("scenario_type").size().to_dict() == {"a": 5, "b": 1, "c": 4}
    assert "zz_train" not in set(pool["token"])
    assert short_types(pool, cfg.types, cfg.pool_per_type) == {"b": 1, "c": 4}
    assert short_types(pool, ("a", "missing"), 2) == {"missing": 0}


def test_random_split_is_deterministic_and_seeded():
    a, b = random_split(_split(), _cfg(seed=3)), random_split(_split(), _cfg(seed=3))
    pd.testing.assert_frame_equal(a, b)
    others = [set(random_split(_split(), _cfg(seed=s))["token"]) for s in range(6)]
    assert len({frozenset(o) for o in others}) > 1
    assert a.groupby("scenario_type").size().to_dict() == {"a": 2, "b": 1, "c": 2}


def test_fourteen_challenge_types():
    assert len(set(CHALLENGE_TYPES)) == 14
