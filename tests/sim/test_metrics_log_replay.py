"""End to end: log replay through the simulator scores high under the nuPlan metrics."""

from __future__ import annotations

import numpy as np
import pytest

from cafe_ad.sim.metrics import MetricsConfig
from cafe_ad.sim.planners.log_replay import log_replay_factory
from cafe_ad.sim.results import MetricsEvaluator, results_table
from cafe_ad.sim.runner import ScenarioRef, run_scenarios
from tests.sim import world
from tests.sim.metric_fixtures import metrics_config

N_FRAMES = 400  # 20 s at 20 Hz: a 15 s window anchored at 3 s fits
ANCHOR = 60


def _straight(n: int) -> world.LogSpec:
    t = np.arange(n) * world.FRAME_US * 1e-6
    v = np.full(n, 8.0)
    return world.LogSpec(
        10.0 + 8.0 * t,
        np.full(n, 0.5 * world.W),
        np.zeros(n),
        v,
        np.zeros(n),
        tracks=[world.moving(n, 60.0, 0.5 * world.W, 8.0), world.moving(n, 30.0, 1.5 * world.W, 9.0)],
    )


@pytest.mark.parametrize("spec_fn", [_straight, world.curvy_expert], ids=["straight", "lane_change"])
def test_log_replay_scores_high(tmp_path, maps_root, sim_cfg, scenario_cfg, spec_fn):
    db = tmp_path / "replay.db"
    tokens = world.write_log(db, spec_fn(N_FRAMES))
    cfg: MetricsConfig = metrics_config()
    res = run_scenarios(
        [ScenarioRef(db, tokens[ANCHOR], "unknown")],
        log_replay_factory(sim_cfg.log_replay),
        "nonreactive",
        1,
        False,
        config=sim_cfg,
        scenario_cfg=scenario_cfg,
        maps_root=maps_root,
        maps_version="nuplan-maps-v1.0",
        on_history=MetricsEvaluator(cfg),
        keep_history=False,
    )
    table = results_table(res, ["replay"], "log_replay", "nonreactive", "test")
    row = table.iloc[0]
    assert row["status"] == "ok", row["traceback"]
    for m in (
        "no_ego_at_fault_collisions",
        "drivable_area_compliance",
        "driving_direction_compliance",
        "ego_is_making_progress",
        "time_to_collision_within_bound",
        "speed_limit_compliance",
    ):
        assert row[m] == 1.0, m
    assert row["ego_progress_along_expert_route"] > 0.95
    assert row["score"] > 0.85
    print({k: row[k] for k in table.columns if not k.startswith("traceback")})
