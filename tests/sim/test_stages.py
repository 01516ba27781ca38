"""The mine and evaluate stages end to end on a tiny nuPlan-format root (the simulator tests' world).

The root holds two logs (a straight drive, a lane change); the split and tag tables are written
by hand, so the stages run without extract/split. Mining uses log replay (fast); evaluate runs
log replay and IDM, records a broken scenario as failed with its traceback, and refuses a learned
planner whose checkpoint is missing.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
import yaml

from cafe_ad import outputs
from cafe_ad.cli import main
from cafe_ad.config import read_yaml
from cafe_ad.model.config import load_model_config
from cafe_ad.model.planner_model import CafeModel
from cafe_ad.model.variants import get_variant
from cafe_ad.outputs import EVAL_DIR, POOL_RESULTS, SCENARIO_KEY
from cafe_ad.outputs import EVAL_REPORT_DIR as REPORT_DIR
from cafe_ad.outputs import MINE_REPORT as REPORT
from cafe_ad.outputs import mined_split_path as split_path
from cafe_ad.sim.evaluation import EVAL_PLANNERS
from cafe_ad.sim.mining import CHALLENGE_TYPES
from tests.sim import world
from tests.sim.test_metrics_log_replay import N_FRAMES, _straight
from tests.support.feature_world import PARAMS

ANCHOR, LATE = 60, 80  # frames (20 Hz): LATE is 1 s after ANCHOR, inside the 15 s threshold
S_TO_US = 1_000_000


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> tuple[Path, Path, dict]:
    """(out_root, params file, {name: tokens}) with the logs, split and tag tables in place."""
    out = tmp_path_factory.mktemp("stages")
    data = out / "nuplan"
    world.write_root(data / "maps")
    logs = {}
    for name, spec in (("straight", _straight(N_FRAMES)), ("curvy", world.curvy_expert(N_FRAMES))):
        db = data / "nuplan-v1.1" / "splits" / "test" / f"{name}.db"
        db.parent.mkdir(parents=True, exist_ok=True)
        logs[name] = world.write_log(db, spec)
    ts = lambda frame: int(world.T0_US + frame * world.FRAME_US)  # noqa: E731
    split = pd.DataFrame(
        {
            "token": [logs["straight"][ANCHOR], logs["straight"][LATE], logs["curvy"][ANCHOR], logs["curvy"][LATE]],
            "log_name": ["straight", "straight", "curvy", "curvy"],
            "scenario_type": ["high_magnitude_speed", "high_magnitude_speed", "changing_lane", "changing_lane"],
            "split": ["test", "test", "test", "train"],
            "timestamp_us": [ts(ANCHOR), ts(LATE), ts(ANCHOR), ts(LATE)],
        }
    )
    tags = pd.concat(
        [
            split[["token", "scenario_type"]],
            pd.DataFrame(
                {"token": [logs["straight"][ANCHOR]] * 2, "scenario_type": ["following_lane_with_lead", "stationary"]}
            ),
        ]
    )
    tags["expert_moves"] = True  # the straight expert drives on: its stationary tag is a stuck-ego case
    log_rows = pd.DataFrame(
        {"log_name": ["straight", "curvy"], "location": [world.MAP_NAME] * 2, "map_available": [True, True]}
    )
    for rel, table in ((outputs.SPLIT, split), (outputs.SCENARIOS, tags), (outputs.LOGS, log_rows)):
        (out / rel).parent.mkdir(parents=True, exist_ok=True)
        table.to_parquet(out / rel)
    params = read_yaml(PARAMS)
    params["data"].update(nuplan_root=None, synthetic_root=str(data))
    params["mine"].update(planner="log_replay", pool_per_type=2, keep_per_type=1, workers=1)
    params["scenario"]["duration_s"] = 6.0  # 60 iterations: the stages, not long drives, are under test
    params["train"]["out_dir"] = str(out / "train")
    (out / "params.yaml").write_text(yaml.safe_dump(params))
    return out, out / "params.yaml", logs


def _cli(*args) -> int:
    return main([*args])


def _evaluate(root, planner, obs="nonreactive", split="hard", workers=1) -> tuple[int, pd.DataFrame, dict]:
    out, params, _ = root
    rc = _cli(
        "evaluate",
        "--planner",
        planner,
        "--observation",
        obs,
        "--split",
        split,
        "--params",
        str(params),
        "--out-root",
        str(out),
        "--workers",
        str(workers),
        "--no-progress",
    )
    stem = f"{planner}_{obs}_{split}"
    if rc != 0:
        return rc, pd.DataFrame(), {}
    return (
        rc,
        pd.read_parquet(out / EVAL_DIR / f"{stem}.parquet"),
        json.loads((out / REPORT_DIR / f"{stem}.json").read_text()),
    )


@pytest.fixture(scope="module")
def mined(root):
    out, params, _ = root
    assert _cli("mine", "--params", str(params), "--out-root", str(out), "--no-progress") == 0
    return json.loads((out / REPORT).read_text())


def test_mine_writes_splits_and_reports_absent_types(root, mined):
    out, _, logs = root
    hard, rnd = pd.read_parquet(out / split_path("hard")), pd.read_parquet(out / split_path("random"))
    pool = pd.read_parquet(out / POOL_RESULTS)
    # candidates: 3 (type, token) pairs; the LATE straight token is thinned (1 s after ANCHOR), the
    # curvy LATE token is in train; the ANCHOR straight token counts for both of its types
    want = {
        ("changing_lane", logs["curvy"][ANCHOR]),
        ("following_lane_with_lead", logs["straight"][ANCHOR]),
        ("high_magnitude_speed", logs["straight"][ANCHOR]),
    }
    assert set(zip(pool.scenario_type, pool.token)) == want
    assert (pool["status"] == "ok").all(), pool["traceback"].dropna().tolist()
    assert set(zip(hard.scenario_type, hard.token)) == want  # K = 1 of one candidate each
    assert set(zip(rnd.scenario_type, rnd.token)) == want
    assert hard["score"].between(0, 1).all()
    assert mined["num_candidates"] == 3 and mined["num_hard"] == 3
    assert set(mined["absent_types"]) == set(CHALLENGE_TYPES) - {t for t, _ in want}
    assert mined["short_types_pool"] == {t: 0 for t in mined["absent_types"]} | {t: 1 for t, _ in want}
    assert mined["short_types_hard"] == {t: 0 for t in mined["absent_types"]}
    still = pd.read_parquet(out / split_path("stationary"))
    assert list(zip(still.scenario_type, still.token)) == [("stationary", logs["straight"][ANCHOR])]
    assert mined["num_stationary"] == 1 and mined["stationary_per_type"]["stationary"] == 1
    assert mined["logs_without_map"] == {}


def test_mine_leaves_out_the_logs_whose_map_does_not_load():
    from cafe_ad.stages.mine import _without_map

    split = pd.DataFrame({"token": ["a", "b", "c"], "log_name": ["pit", "bos", "bos"]})
    logs = pd.DataFrame(
        {
            "log_name": ["pit", "bos"],
            "location": ["us-pa-pittsburgh-hazelwood", "us-ma-boston"],
            "map_available": [True, False],
        }
    )
    kept, no_map = _without_map(split, logs)
    assert kept["token"].tolist() == ["a"] and no_map == {"us-ma-boston": 1}


def test_evaluate_log_replay_writes_every_metric_and_type(root, mined):
    rc, table, doc = _evaluate(root, "log_replay")
    assert rc == 0
    assert len(table) == 3 and (table["status"] == "ok").all()
    assert doc["benchmark"] == "CLS-NR" and doc["num_scenarios"] == 3 and doc["num_failed"] == 0
    assert set(doc["per_type"]) == set(table["scenario_type"])
    assert set(doc["metrics"]) >= {
        "no_ego_at_fault_collisions",
        "drivable_area_compliance",
        "ego_is_comfortable",
        "ego_progress_along_expert_route",
        "time_to_collision_within_bound",
    }
    assert doc["score"] == pytest.approx(table["score"].mean())
    assert doc["score"] > 0.85  # the expert on a clean world


def test_evaluate_open_loop_scores_ols(root, mined):
    """The 'open_loop' observation: the ego replays the log, the score is nuPlan's OLS; the
    expert's own plans (log replay) score about 1, IDM's are scored beside."""
    rc, table, doc = _evaluate(root, "log_replay", obs="open_loop")
    assert rc == 0 and doc["benchmark"] == "OLS" and (table["status"] == "ok").all()
    assert doc["score"] == pytest.approx(1.0, abs=1e-2)
    assert doc["metrics"]["planner_miss_rate_within_bound"] == 1.0
    rc, table, doc = _evaluate(root, "idm", obs="open_loop")
    assert rc == 0 and doc["benchmark"] == "OLS" and 0.0 <= doc["score"] <= 1.0
    assert table["ego_expert_l2_error.max"].max() == pytest.approx(0.0, abs=1e-9)  # the ego is the log


def test_evaluate_is_deterministic_across_worker_counts(root, mined):
    _, one, doc1 = _evaluate(root, "idm", obs="reactive", workers=1)
    _, two, doc2 = _evaluate(root, "idm", obs="reactive", workers=2)
    assert doc1 == doc2 and doc1["benchmark"] == "CLS-R"
    metric_cols = [c for c in one.columns if c not in ("wall_s", "traceback")]
    pd.testing.assert_frame_equal(one[metric_cols], two[metric_cols])


def test_failed_scenario_is_recorded_and_scored_zero(root, mined):
    out, _, logs = root
    hard = pd.read_parquet(out / split_path("hard"))
    broken = pd.DataFrame(
        {
            "token": ["00000000deadbeef"],
            "log_name": ["straight"],
            "scenario_type": ["stopping_with_lead"],
            "timestamp_us": [0],
            "score": [np.nan],
            "status": ["ok"],
        }
    )
    pd.concat([hard, broken]).to_parquet(out / split_path("broken"))
    from cafe_ad.sim.evaluation import simulate_table

    table = simulate_table(
        pd.read_parquet(out / split_path("broken"))[list(SCENARIO_KEY)],
        "log_replay",
        "nonreactive",
        "broken",
        1,
        root[1],
        False,
        out,
    )
    bad = table[table["token"] == "00000000deadbeef"].iloc[0]
    assert bad["status"] == "failed" and "no MergedPointCloud lidar_pc with token" in bad["traceback"]
    from cafe_ad.config import load_section
    from cafe_ad.sim.metrics.config import MetricsConfig
    from cafe_ad.sim.results import metrics_document

    doc = metrics_document(table, load_section(MetricsConfig, "metrics", root[1]), failed_as_zero=True)
    assert doc["num_failed"] == 1 and doc["per_type"]["stopping_with_lead"]["score"] == 0.0
    assert doc["score"] == pytest.approx(table["score"].fillna(0.0).mean())
    # the devkit's aggregate (the default): a failed simulation has no metrics and is left out
    doc = metrics_document(table, load_section(MetricsConfig, "metrics", root[1]), failed_as_zero=False)
    assert doc["num_failed"] == 1 and doc["failed_tokens"] == ["00000000deadbeef"]
    assert doc["score"] == pytest.approx(table.loc[table["status"] == "ok", "score"].mean())


def test_missing_checkpoint_names_the_file(root, mined, capsys):
    rc, _, _ = _evaluate(root, "cafe_hybrid")
    assert rc == 1
    assert str(root[0] / "train" / "cafe" / "model.pt") in capsys.readouterr().err


def test_planner_names_cover_the_report_tables():
    rows = read_yaml(PARAMS)["report"]
    for _, name in rows["table1"] + rows["table2"]:
        assert name in EVAL_PLANNERS, name
    assert EVAL_PLANNERS["pluto"].kind == "learned" and EVAL_PLANNERS["pluto_hybrid"].kind == "hybrid"


def test_learned_planners_load_their_variant_checkpoint(root, tmp_path):
    """``pluto`` / ``pluto_hybrid`` load <train.out_dir>/pluto/model.pt (the wiring; the learned
    planner's closed-loop behaviour is the planners' tests' business), and build their features
    from the configuration stored in it: a changed ``cache:`` section in params.yaml is ignored."""
    from cafe_ad.config import load_section
    from cafe_ad.features.config import FeatureConfig
    from cafe_ad.model.export import export_model
    from cafe_ad.sim.evaluation import build_planner_factory
    from cafe_ad.sim.planners.hybrid import HybridPlanner
    from cafe_ad.sim.planners.learned import LearnedPlanner
    from cafe_ad.training.config import load_train_config

    out, params, _ = root
    torch.manual_seed(0)
    saved = CafeModel(load_model_config(params), 4, get_variant("pluto")).eval()
    trained_on = load_section(FeatureConfig, "cache", params)
    ckpt = out / "train" / "pluto" / "model.pt"
    ckpt.parent.mkdir(parents=True, exist_ok=True)
    export_model(
        ckpt,
        saved,
        load_model_config(params),
        trained_on,
        load_train_config(params),
        "pluto",
        [f"type_{i}" for i in range(4)],
    )
    changed = yaml.safe_load(params.read_text())
    changed["cache"]["radius_m"] = trained_on.radius_m + 17.0
    changed["cache"]["max_agents"] = trained_on.max_agents + 3
    changed_params = tmp_path / "params.yaml"
    changed_params.write_text(yaml.safe_dump(changed))
    assert load_section(FeatureConfig, "cache", changed_params) != trained_on
    for name, cls in (("pluto", LearnedPlanner), ("pluto_hybrid", HybridPlanner)):
        planner = build_planner_factory(name, changed_params, out)(None)  # the factories ignore the scenario
        assert isinstance(planner, cls)
        assert planner.feature_cfg == trained_on, "the planner must use the features it was trained on"
        for (k, a), (_, b) in zip(saved.state_dict().items(), planner.model.state_dict().items()):
            assert torch.equal(a, b), k
    # an old-format model.pt (a pickled module) is refused, naming the file
    torch.save({"model": saved}, ckpt)
    with pytest.raises(ValueError, match="model.pt"):
        build_planner_factory("pluto", params, out)
