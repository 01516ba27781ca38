"""The split: deterministic, log-disjoint, token lists honoured, caps, dominant mask on train."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest

from cafe_ad.outputs import TokenListCheck
from cafe_ad.scenarios.config import FilterConfig, SplitConfig
from cafe_ad.scenarios.filter import ScenarioFilter, apply_filter
from cafe_ad.scenarios.split import make_split
from cafe_ad.scenarios.token_files import read_token_list

NO_FILTER = FilterConfig(None, None, None, None, None)
CFG = SplitConfig(
    seed=3,
    train_size=150,
    token_list=None,
    max_per_type=None,
    test_log_fraction=0.2,
    val_log_fraction=0.2,
    test_covers_types=False,
    test_log_fraction_max=0.2,
    test_size=None,
    val_size=None,
    filter=NO_FILTER,
)
COVER = dataclasses.replace(CFG, test_covers_types=True, test_log_fraction_max=0.4)
TYPES = ["stationary", "high_magnitude_speed", "changing_lane", "starting_left_turn"]


def _metadata(n_logs: int = 10, per_log: int = 40, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    n = n_logs * per_log
    tok = [f"{i:016x}" for i in range(n)]
    return pd.DataFrame(
        {
            "token": tok,
            "log_name": [f"log{i // per_log:02d}" for i in range(n)],
            "map_name": np.where(np.arange(n) // per_log % 2, "us-ma-boston", "us-nv-las-vegas-strip"),
            "timestamp_us": np.arange(n, dtype=np.int64),
            "scenario_type": rng.choice(TYPES, n, p=[0.6, 0.3, 0.05, 0.05]),
        }
    )


def test_deterministic_and_seed_sensitive() -> None:
    md = _metadata()
    a, b = make_split(md, CFG), make_split(md.sample(frac=1.0, random_state=1), CFG)
    pd.testing.assert_frame_equal(a.table, b.table)
    c = make_split(md, dataclasses.replace(CFG, seed=4))
    assert not a.table["token"].equals(c.table["token"]) or a.report.test_logs != c.report.test_logs


def test_logs_are_disjoint_between_splits() -> None:
    res = make_split(_metadata(), CFG)
    logs = res.table.groupby("split")["log_name"].apply(set)
    assert set(logs.index) == {"train", "val", "test"}
    assert not (logs["train"] & logs["test"]) and not (logs["val"] & logs["test"]) and not (logs["train"] & logs["val"])
    assert len(res.report.test_logs) == 2 and len(res.report.val_logs) == 2
    assert res.report.num_train == 150 and (res.table["split"] == "test").sum() == 80


def test_max_per_type_caps_train() -> None:
    res = make_split(_metadata(), dataclasses.replace(CFG, train_size=10_000, max_per_type=20))
    counts = res.table.loc[res.table["split"] == "train", "scenario_type"].value_counts()
    assert counts.max() <= 20 and counts["stationary"] == 20


def test_token_list_is_honoured_exactly_and_unknown_reported() -> None:
    md = _metadata()
    listed = md["token"].iloc[[0, 5, 41, 399]].tolist() + ["ffffffffffffff01", "ffffffffffffff02"]
    res = make_split(md, dataclasses.replace(CFG, train_size=1), listed)
    train = res.table.loc[res.table["split"] == "train", "token"]
    assert sorted(train) == sorted(listed[:4])
    assert res.report.token_list == TokenListCheck(6, 4, 2, ("ffffffffffffff01", "ffffffffffffff02"))
    held = set(res.report.test_logs) | set(res.report.val_logs)
    assert not held & {"log00", "log01", "log09"}


def test_a_devkit_scenario_filter_yaml_is_a_token_list(tmp_path) -> None:
    """split.token_list may name a published scenario-filter YAML: read as is, unknown tokens reported."""
    from cafe_ad.scenarios.token_files import write_scenario_filter

    md = _metadata()
    listed = md["token"].iloc[[0, 5, 41]].tolist() + ["ffffffffffffff01"]
    path = tmp_path / "test14_hard.yaml"
    write_scenario_filter(path, listed)
    res = make_split(md, dataclasses.replace(CFG, train_size=1), read_token_list(str(path)))
    assert sorted(res.table.loc[res.table["split"] == "train", "token"]) == sorted(listed[:3])
    assert res.report.token_list.unknown == 1 and res.report.token_list.first_unknown == (listed[3],)


def test_read_token_list(tmp_path) -> None:
    p = tmp_path / "tokens.txt"
    p.write_text("00AB12cd34ef5678\n\n# comment\n0011223344556677  # trailing\n")
    assert read_token_list(str(p)) == ["00ab12cd34ef5678", "0011223344556677"]
    p.write_text("nothex\n")
    with pytest.raises(ValueError, match="line 1"):
        read_token_list(str(p))


def test_dominant_mask_uses_train_counts_with_tie() -> None:
    # train logs only: counts a=6, b=4, c=2 (mean 4): b ties and is not dominant
    types = ["a"] * 6 + ["b"] * 4 + ["c"] * 2
    md = pd.DataFrame(
        {
            "token": [f"{i:016x}" for i in range(12)],
            "log_name": "L",
            "map_name": "m",
            "timestamp_us": np.arange(12),
            "scenario_type": types,
        }
    )
    cfg = dataclasses.replace(CFG, train_size=100, test_log_fraction=0.0, val_log_fraction=0.0)
    res = make_split(md, cfg)
    assert res.dominant["dominant_types"] == ["a"] and res.dominant["mean_count_per_type"] == 4.0
    assert res.type_ids == {"a": 0, "b": 1, "c": 2}
    assert res.table.loc[res.table["dominant"], "scenario_type"].unique().tolist() == ["a"]
    assert res.table["type_id"].tolist() == [res.type_ids[t] for t in res.table["scenario_type"]]


def test_multi_tag_token_gets_max_of_allowed_types() -> None:
    md = pd.DataFrame(
        {
            "token": ["t1", "t1", "t1", "t2"],
            "log_name": "L",
            "map_name": "m",
            "timestamp_us": [0, 0, 0, 1],
            "scenario_type": ["changing_lane", "stationary", "high_magnitude_speed", "stationary"],
        }
    )
    all_types = apply_filter(md, ScenarioFilter(), 0)
    assert all_types.set_index("token")["scenario_type"].to_dict() == {"t1": "stationary", "t2": "stationary"}
    some = apply_filter(md, ScenarioFilter(scenario_types=("changing_lane", "high_magnitude_speed")), 0)
    assert some.set_index("token")["scenario_type"].to_dict() == {"t1": "high_magnitude_speed"}


def test_filter_fields() -> None:
    md = _metadata()
    f = apply_filter(md, ScenarioFilter(map_names=("us-ma-boston",), log_names=("log01", "log02", "log03")), 0)
    assert set(f["log_name"]) == {"log01", "log03"}
    f = apply_filter(md, ScenarioFilter(num_per_type=5), 7)
    assert f["scenario_type"].value_counts().max() == 5
    pd.testing.assert_frame_equal(f, apply_filter(md, ScenarioFilter(num_per_type=5), 7))
    f = apply_filter(md, ScenarioFilter(scenario_tokens=tuple(md["token"][:3])), 0)
    assert f["token"].tolist() == md["token"][:3].tolist()


def _rare_type_metadata(n_logs: int = 10, per_log: int = 30) -> pd.DataFrame:
    """Common types in every log; each rare type in exactly one log (logs 1, 4 and 7)."""
    md = _metadata(n_logs, per_log, seed=5)
    md["scenario_type"] = np.where(np.arange(len(md)) % 2, "stationary", "high_magnitude_speed")
    rare = {1: "changing_lane", 4: "starting_left_turn", 7: "behind_long_vehicle"}
    for log, name in rare.items():
        md.loc[log * per_log, "scenario_type"] = name
    return md


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_type_cover_brings_every_type_to_test(seed: int) -> None:
    md = _rare_type_metadata()
    cfg = dataclasses.replace(COVER, seed=seed)
    res = make_split(md, cfg)
    test = res.table[res.table["split"] == "test"]
    assert set(test["scenario_type"]) == set(md["scenario_type"])
    # three rare types in three logs: test grows from 2 to 3 logs (0.4 x 10 allows 4), no further
    assert res.report.test_logs == ("log01", "log04", "log07")
    logs = res.table.groupby("split")["log_name"].apply(set)
    assert not (logs["train"] & logs["test"]) and not (logs["val"] & logs["test"]) and not (logs["train"] & logs["val"])
    assert len(res.report.val_logs) == 2
    # deterministic: the same params give the same split, whatever the row order
    again = make_split(md.sample(frac=1.0, random_state=seed), cfg)
    pd.testing.assert_frame_equal(res.table, again.table)


def test_type_cover_counts_every_tag_of_a_token() -> None:
    # the rare type is a second tag of a token labelled by MAX(type) as another type
    md = _rare_type_metadata()
    extra = md.iloc[[5 * 30]].assign(scenario_type="near_multiple_vehicles")  # a token of log05
    res = make_split(pd.concat([md, extra], ignore_index=True), COVER)
    assert "log05" in res.report.test_logs


def test_type_cover_is_capped_when_the_logs_do_not_allow() -> None:
    md = _rare_type_metadata()
    cfg = dataclasses.replace(COVER, test_log_fraction_max=0.2)  # 2 test logs for 3 rare types
    res = make_split(md, cfg)
    test_types = set(res.table.loc[res.table["split"] == "test", "scenario_type"])
    assert len(res.report.test_logs) == 2 and len(test_types) == 4  # 2 common + 2 of the 3 rare


def test_random_test_logs_miss_rare_types() -> None:
    # the reason for the cover: seeded random test logs leave single-log types out of test
    md = _rare_type_metadata()
    missed = [
        len(
            set(md["scenario_type"])
            - set(make_split(md, dataclasses.replace(CFG, seed=s)).table.query("split == 'test'")["scenario_type"])
        )
        for s in range(4)
    ]
    assert max(missed) > 0


def test_greedy_cover_prefers_new_types_then_the_seeded_order() -> None:
    from cafe_ad.scenarios.cover import greedy_cover

    present = np.array([[1, 1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 1], [1, 1, 1, 0]], bool)
    assert greedy_cover(present, np.arange(4), 1, 4).tolist() == [3, 2]  # 3 new, then the last one
    # n_min filled in order, but log 0 holds the last copy of type 1 outside test: log 1 instead
    assert greedy_cover(present, np.arange(4), 3, 4).tolist() == [3, 2, 1]
    assert greedy_cover(present, np.array([1, 0, 2, 3]), 3, 4).tolist() == [3, 2, 1]
    assert greedy_cover(present, np.arange(4), 1, 1).tolist() == [3]


def test_greedy_cover_leaves_every_shared_type_outside_test() -> None:
    from cafe_ad.scenarios.cover import greedy_cover

    # types 0 and 1 are in two logs each, type 2 in log 2 alone: log 0 (two new types) goes to test,
    # then logs 3 and 4 hold the last other copies of types 1 and 0 and stay out; log 2 goes in
    present = np.array([[1, 1, 0], [0, 0, 0], [0, 0, 1], [0, 1, 0], [1, 0, 0]], bool)
    picked = greedy_cover(present, np.arange(5), 1, 4).tolist()
    assert picked == [0, 2]
    outside = np.setdiff1d(np.arange(5), picked)
    assert present[outside][:, [0, 1]].any(axis=0).all()
