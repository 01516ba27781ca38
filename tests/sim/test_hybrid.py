"""Hybrid post-processing: candidate rescoring, the no-centreline fallback counter, emergency brake."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from cafe_ad.config import load_section
from cafe_ad.features.config import FeatureConfig
from cafe_ad.model.config import load_model_config
from cafe_ad.model.planner_model import CafeModel
from cafe_ad.model.variants import PLUTO
from cafe_ad.sim.config import load_sim_config
from cafe_ad.sim.planners import planner_factory
from cafe_ad.sim.planners.hybrid import Candidates, HybridEvaluator, select
from cafe_ad.sim.planners.pdm.centerline import pdm_centerline
from cafe_ad.sim.planners.pdm.emergency import hybrid_brake_mode
from cafe_ad.sim.planners.pdm.forecast import constant_velocity_forecast
from cafe_ad.sim.planners.pdm.map_index import DrivableIndex
from cafe_ad.sim.planners.route import RouteLanes
from tests.sim.planner_world import LANE1_Y, ROUTE, closed_loop, controller, ego_at, objects, planner_cfg, world_api
from tests.support.feature_world import OX, PARAMS

FEATURES = load_section(FeatureConfig, "cache", PARAMS)  # the features the untrained model is run with


@pytest.fixture(scope="module")
def api():
    return world_api()


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(0)
    return CafeModel(load_model_config(PARAMS), 4, PLUTO).eval()


def test_select_combines_rule_and_learning():
    rule = np.array([0.8, 0.7, 0.1])
    learn = np.array([0.0, 0.5, 1.0])
    assert select(rule, learn, 0.3) == 1  # 0.8 < 0.85 > 0.4
    assert select(rule, learn, 0.0) == 0


def test_rescoring_picks_best_combined(api):
    cfg = planner_cfg()
    ego = ego_at(20.0, 8.0)[-1]
    route = RouteLanes.build(api, ROUTE)
    center, _ = pdm_centerline(api, route, np.array([float(ego.x), float(ego.y)]), 0.0, cfg.pdm.lookahead_roadblocks)
    index = DrivableIndex(api)
    ev = HybridEvaluator(cfg.hybrid, controller(), index, index.route_mask(route.lane_ids))
    fc = constant_velocity_forecast(objects([45.0]), np.array([OX + 21.5, LANE1_Y]), [], cfg.pdm.forecast)
    t = np.arange(81) * 0.1
    go = OX + 20.0 + 8.0 * t  # runs into the stopped car at x = 45
    stop = OX + 20.0 + np.where(t < 4.0, 8.0 * t - t**2, 16.0)
    x = np.stack([go, stop, stop])
    y = np.stack([np.full(81, LANE1_Y), np.full(81, LANE1_Y), np.full(81, LANE1_Y - 2.5)])
    cand = Candidates(t, x, y, np.zeros_like(x), np.array([0.9, 0.05, 0.05]))
    best, rule, final = ev.evaluate(ego, cand, fc, center)
    assert rule.score[0] == 0.0  # at-fault collision despite the top learning score
    assert rule.score[2] < rule.score[1]  # off the road
    assert best == 1 and final[1] == pytest.approx(rule.score[1] + 0.3 * 0.05)
    assert best == int(np.argmax(rule.score + 0.3 * cand.learning_score))


def test_hybrid_brake_mode():
    cfg = planner_cfg().hybrid.emergency
    assert hybrid_brake_mode(np.inf, 3.0, cfg) is None
    assert hybrid_brake_mode(2.5, 3.0, cfg) == "soft"  # 2.5 <= 3 s and > 3/4.05 + 0.5
    assert hybrid_brake_mode(1.0, 3.0, cfg) == "hard"
    assert hybrid_brake_mode(1.0, 9.0, cfg) is None  # faster than 8 m/s


def test_fallback_counted_without_centerline_or_reference_line(api, model, monkeypatch):
    from cafe_ad.sim.planner import PlannerInitialization, PlannerInput, SimulationIteration
    from cafe_ad.sim.planners import hybrid as hybrid_mod
    from tests.sim.planner_world import lights

    cfg = planner_cfg()
    ego = ego_at(20.0, 5.0, n=21, time_us=2_000_000)
    obs = tuple(objects([60.0]) for _ in range(21))
    inp = PlannerInput(SimulationIteration(0, 2_000_000), ego, obs, lights(False))
    # 1) a route the map does not know: neither reference lines nor a centreline
    planner = planner_factory("hybrid", cfg, load_sim_config(PARAMS), model, FEATURES)(None)
    planner.initialize(PlannerInitialization(api, ("424242",), None))
    assert len(planner.compute_trajectory(inp)) == 81 and planner.fallback_count == 1
    # 2) reference lines but no centreline (Dijkstra found nothing): the learned argmax, counted
    monkeypatch.setattr(hybrid_mod, "pdm_centerline", lambda *args: (None, []))
    planner = planner_factory("hybrid", cfg, load_sim_config(PARAMS), model, FEATURES)(None)
    planner.initialize(PlannerInitialization(api, ROUTE, None))
    learned = planner_factory("learned", cfg, load_sim_config(PARAMS), model, FEATURES)(None)
    learned.initialize(PlannerInitialization(api, ROUTE, None))
    for _ in range(2):
        traj = planner.compute_trajectory(inp)
    assert planner.fallback_count == 2 and planner.last_final is None
    assert np.allclose(traj.x, learned.compute_trajectory(inp).x)


def test_hybrid_runs_on_route_and_is_deterministic(api, model):
    cfg = planner_cfg()
    runs = []
    for _ in range(2):
        planner = planner_factory("hybrid", cfg, load_sim_config(PARAMS), model, FEATURES)(None)
        runs.append(
            closed_loop(planner, api, ego_at(20.0, 5.0, n=21, time_us=2_000_000), lambda t: objects([60.0]), False, 3)
        )
        assert planner.fallback_count == 0
        n_modes = load_model_config(PARAMS).num_modes
        assert 2 <= len(planner.last_final) <= cfg.hybrid.top_k + 1 and len(planner.last_final) <= 3 * n_modes + 1
    assert np.array_equal(runs[0].x, runs[1].x)


def test_learned_planner_output_is_global(api, model):
    cfg = planner_cfg()
    planner = planner_factory("learned", cfg, load_sim_config(PARAMS), model, FEATURES)(None)
    states = closed_loop(planner, api, ego_at(20.0, 5.0, n=21, time_us=2_000_000), lambda t: objects([80.0]), False, 2)
    assert np.all(np.isfinite(states.x)) and abs(states.x[0] - (OX + 20.0)) < 1e-6
