"""Log replay on a small synthetic root scores high, for the reasons we know, and deterministically.

One 90-s log of the synthetic world (the params' synth section, its seed) is written to a temp
folder; scenarios are anchored every 15 s. The expert drives the logged poses, so every point it
loses is an artifact of the world or of the metrics, never of a planner: the floors below were
measured on this log (see the evaluate helper's report for the explanation of each lost point).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cafe_ad.config import load_section, read_yaml
from cafe_ad.nuplan.log_reader import LogDB
from cafe_ad.nuplan.scenario import load_scenario_config
from cafe_ad.sim.config import load_sim_config
from cafe_ad.sim.evaluation import build_planner_factory
from cafe_ad.sim.metrics.config import MetricsConfig
from cafe_ad.sim.results import MetricsEvaluator, results_table
from cafe_ad.sim.runner import ScenarioRef, run_scenarios
from tests.support.feature_world import PARAMS

LOG_S = 90.0
SPACING_S, LEAD_S, WINDOW_S = 15.0, 3.0, 15.0  # anchors every 15 s with their whole window in the log
MAPS_VERSION = "nuplan-maps-v1.0"


@pytest.fixture(scope="module")
def synth_root(tmp_path_factory) -> tuple[Path, list[ScenarioRef]]:
    from cafe_ad.synth.config import synth_config_from_mapping
    from cafe_ad.synth.generator import generate

    root = tmp_path_factory.mktemp("synth") / "nuplan"
    cfg = synth_config_from_mapping(read_yaml(PARAMS)["synth"], source=str(PARAMS))
    generate(root, dataclasses.replace(cfg, logs=1, log_duration_s=LOG_S), workers=1, progress=False)
    (db,) = sorted(root.rglob("*.db"))
    with LogDB(db) as log:
        ego = log.ego_poses_all()
    t = (np.asarray(ego.timestamp_us) - ego.timestamp_us[0]) * 1e-6
    starts = np.arange(LEAD_S, t[-1] - (WINDOW_S - LEAD_S), SPACING_S)
    return root, [ScenarioRef(db, str(ego.token[int(np.searchsorted(t, a))]), "unknown") for a in starts]


def _replay(synth_root, observation: str, workers: int) -> pd.DataFrame:
    root, refs = synth_root
    res = run_scenarios(
        refs,
        build_planner_factory("log_replay", PARAMS),
        observation,
        workers,
        False,
        config=load_sim_config(PARAMS),
        scenario_cfg=load_scenario_config(PARAMS),
        maps_root=root / "maps",
        maps_version=MAPS_VERSION,
        on_history=MetricsEvaluator(load_section(MetricsConfig, "metrics", PARAMS)),
        keep_history=False,
    )
    return results_table(res, [r.db_path.stem for r in refs], "log_replay", observation, "synth")


@pytest.fixture(scope="module")
def nonreactive(synth_root) -> pd.DataFrame:
    return _replay(synth_root, "nonreactive", 2)


def test_log_replay_scores_high_on_the_synthetic_world(nonreactive):
    t = nonreactive
    assert len(t) >= 5 and (t["status"] == "ok").all(), t["traceback"].dropna().tolist()
    print(
        t[
            [
                "token",
                "score",
                "drivable_area_compliance",
                "time_to_collision_within_bound",
                "ego_progress_along_expert_route",
            ]
        ].to_string()
    )
    # the expert never drives against traffic, always makes progress and keeps (almost) to the
    # limits: its speed factor reaches 1.05 x the limit, far below the 2.23 m/s tolerance
    for m in ("driving_direction_compliance", "ego_is_making_progress"):
        assert (t[m] == 1.0).all(), (m, t[m].tolist())
    assert t["speed_limit_compliance"].min() > 0.99
    # progress: the history ends one iteration before the expert's route does (T = N - 1 frames)
    assert t["ego_progress_along_expert_route"].min() > 0.95
    # most scenarios are (nearly) perfect; the mean carries the world's artifacts (measured on
    # this log: scores 0.683 (TTC 0.9 s to a crossing car), 0.997, 1.0, 0.0 (the expert
    # sideswipes an oncoming car on a curve), 1.0 -> mean 0.736)
    assert t["score"].median() >= 0.99
    assert t["score"].mean() >= FLOOR_NR


def test_log_replay_scores_are_deterministic(synth_root, nonreactive):
    again = _replay(synth_root, "nonreactive", 1)
    cols = [c for c in nonreactive.columns if c not in ("wall_s", "traceback")]
    pd.testing.assert_frame_equal(nonreactive[cols], again[cols])


def test_log_replay_reactive_floor(synth_root):
    t = _replay(synth_root, "reactive", 2)
    assert (t["status"] == "ok").all(), t["traceback"].dropna().tolist()
    assert t["score"].mean() >= FLOOR_R


FLOOR_NR = 0.70  # measured 0.736 (CLS-NR over the 5 scenarios)
FLOOR_R = 0.75  # measured 0.798: the crossing car is an IDM agent there, the first scenario's TTC breach goes
