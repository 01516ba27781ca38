"""The closed loop: log replay follows the expert, runs are deterministic, failures are contained."""

from __future__ import annotations

import numpy as np
import pytest

from cafe_ad.sim.planners.log_replay import LogReplayPlanner, log_replay_factory
from cafe_ad.sim.runner import STATUS_FAILED, STATUS_OK, ScenarioRef, run_scenarios
from cafe_ad.sim.scenario import SimScenario
from tests.sim import world

N_FRAMES, ANCHOR = 400, 100  # window frames 40 .. 340 (151 iterations), 20 past frames


@pytest.fixture(scope="module")
def curvy(tmp_path_factory):
    path = tmp_path_factory.mktemp("logs") / "curvy.db"
    tokens = world.write_log(path, world.curvy_expert(N_FRAMES))
    return ScenarioRef(path, tokens[ANCHOR], "changing_lane")


def _run(refs, factory, sim_cfg, scenario_cfg, maps_root, workers=1, kind="nonreactive"):
    return run_scenarios(
        refs,
        factory,
        kind,
        workers,
        progress=False,
        config=sim_cfg,
        scenario_cfg=scenario_cfg,
        maps_root=maps_root,
        maps_version="nuplan-maps-v1.0",
    )


def test_scenario_window_and_buffer(curvy, map_api, sim_cfg, scenario_cfg):
    sc = SimScenario.from_log(
        curvy.db_path, curvy.token, map_api, scenario_cfg, sim_cfg.history_buffer_duration_s, curvy.scenario_type
    )
    assert sc.num_iterations == 151 and sc.buffer_size == 22
    np.testing.assert_array_equal(np.diff(sc.time_us), 100_000)
    assert sc.time_us[0] == world.T0_US + (ANCHOR - 60) * world.FRAME_US  # 3 s before the anchor
    assert len(sc.past_ego) == 20 and sc.past_ego.time_us[-1] == sc.time_us[0] - 100_000
    assert sc.route_roadblock_ids == ("100", "300", "200") and sc.meta.scenario_type == "changing_lane"


def test_log_replay_follows_the_expert(curvy, sim_cfg, scenario_cfg, maps_root):
    (res,) = _run([curvy], log_replay_factory(sim_cfg.log_replay), sim_cfg, scenario_cfg, maps_root)
    assert res.status == STATUS_OK, res.error
    h = res.history
    assert len(h) == h.expert.shape[0] - 1 == 150  # iterations 0 .. N-2
    err = np.hypot(h.ego.x - h.expert.x[:-1], h.ego.y - h.expert.y[:-1])
    assert err[0] == 0.0 and err.max() < 0.5  # measured 0.35 m max over 15 s (lane change, 4-8 m/s)
    np.testing.assert_array_equal(h.ego.time_us, h.expert.time_us[:-1])
    assert np.all(h.ego.vy[1:] == 0) and np.all(h.ego.ay[1:] == 0)  # simulated: kinematic bicycle


def test_same_inputs_same_history(curvy, sim_cfg, scenario_cfg, maps_root):
    a = _run([curvy], log_replay_factory(sim_cfg.log_replay), sim_cfg, scenario_cfg, maps_root, kind="reactive")[0]
    b = _run(
        [curvy, curvy],
        log_replay_factory(sim_cfg.log_replay),
        sim_cfg,
        scenario_cfg,
        maps_root,
        workers=2,
        kind="reactive",
    )
    for other in (b[0].history, b[1].history):
        for name in ("x", "y", "heading", "vx", "ax", "steering_angle", "yaw_rate", "time_us"):
            np.testing.assert_array_equal(getattr(a.history.ego, name), getattr(other.ego, name))
        for oa, ob in zip(a.history.observations, other.observations):
            np.testing.assert_array_equal(oa.x, ob.x)
        assert other.map_api is not None


class _Exploding(LogReplayPlanner):
    name = "exploding"

    def compute_trajectory(self, inp):
        if inp.iteration.index == 5:
            raise RuntimeError("planner blew up at iteration 5")
        return super().compute_trajectory(inp)


def test_failing_planner_is_recorded_and_others_run(curvy, sim_cfg, scenario_cfg, maps_root):
    cfg = sim_cfg.log_replay

    def factory(scenario):
        return (_Exploding if scenario.meta.scenario_type == "boom" else LogReplayPlanner)(scenario, cfg)

    refs = [ScenarioRef(curvy.db_path, curvy.token, "boom"), curvy, ScenarioRef(curvy.db_path, "00" * 8, "x")]
    for workers in (1, 2):
        res = _run(refs, factory, sim_cfg, scenario_cfg, maps_root, workers=workers)
        assert [r.status for r in res] == [STATUS_FAILED, STATUS_OK, STATUS_FAILED]
        assert "planner blew up at iteration 5" in res[0].error and "Traceback" in res[0].error
        assert "no MergedPointCloud lidar_pc with token" in res[2].error
        assert res[1].history is not None and len(res[1].history) == 150


def test_open_loop_run_replays_the_log_and_scores_the_plans(curvy, sim_cfg, scenario_cfg, maps_root):
    """'open_loop': the ego is the logged one whatever the planner plans (devkit
    log_play_back_controller); the log after the window comes with the history; the
    expert's own future as the plan scores OLS 1. The window ends at row 340 of 400: rows 342 .. 398 follow."""
    from cafe_ad.config import load_section
    from cafe_ad.sim.metrics.config import MetricsConfig
    from cafe_ad.sim.planners import planner_factory
    from cafe_ad.sim.planners.config import load_planner_config
    from cafe_ad.sim.results import MetricsEvaluator
    from tests.support.feature_world import PARAMS

    idm = planner_factory("idm", load_planner_config(PARAMS), sim_cfg)
    (res,) = _run([curvy], idm, sim_cfg, scenario_cfg, maps_root, kind="open_loop")
    assert res.status == STATUS_OK, res.error
    h = res.history
    np.testing.assert_array_equal(h.ego.x, h.expert.x[: len(h)])
    np.testing.assert_array_equal(h.ego.heading, h.expert.heading[: len(h)])
    assert len(h.expert_future) == 29 and h.expert_future.time_us[0] == h.expert.time_us[-1] + 100_000
    cfg = load_section(MetricsConfig, "metrics", PARAMS)
    (replay,) = _run(
        [curvy], log_replay_factory(sim_cfg.log_replay), sim_cfg, scenario_cfg, maps_root, kind="open_loop"
    )
    row = MetricsEvaluator(cfg, open_loop=True)(replay.history)
    assert row["score"] == pytest.approx(1.0, abs=1e-3)
    assert row["planner_expert_average_l2_error_within_bound.value"] < 0.05


def test_open_loop_calls_the_planner_only_at_the_scored_frames(curvy, sim_cfg, scenario_cfg, maps_root):
    """With the open-loop score's config the planner runs at frames 0, 10, 20, ... (1 Hz of a
    10 Hz run) and the held plan fills the others: every metric of the run, the OLS included,
    equals that of a run calling the planner at every frame; the call count drops tenfold."""
    from cafe_ad.config import load_section
    from cafe_ad.sim.metrics.config import MetricsConfig
    from cafe_ad.sim.planners import planner_factory
    from cafe_ad.sim.planners.config import load_planner_config
    from cafe_ad.sim.results import MetricsEvaluator
    from tests.support.feature_world import PARAMS

    cfg = load_section(MetricsConfig, "metrics", PARAMS)
    calls: list[int] = []
    idm = planner_factory("idm", load_planner_config(PARAMS), sim_cfg)

    def counting(scenario):
        planner = idm(scenario)
        inner = planner.compute_trajectory
        planner.compute_trajectory = lambda inp: (calls.append(inp.iteration.index), inner(inp))[1]
        return planner

    rows = {}
    for name, ol_cfg in (("every", None), ("strided", cfg.open_loop)):
        calls.clear()
        (res,) = run_scenarios(
            [curvy],
            counting,
            "open_loop",
            1,
            progress=False,
            config=sim_cfg,
            scenario_cfg=scenario_cfg,
            maps_root=maps_root,
            maps_version="nuplan-maps-v1.0",
            open_loop_cfg=ol_cfg,
        )
        assert res.status == STATUS_OK, res.error
        rows[name] = (MetricsEvaluator(cfg, open_loop=True)(res.history), list(calls), len(res.history))
    (every, every_calls, n), (strided, strided_calls, n_strided) = rows["every"], rows["strided"]
    assert n == n_strided == 150
    assert every_calls == list(range(150)) and strided_calls == list(range(0, 150, 10))
    assert set(every) == set(strided)
    for key, value in every.items():
        if isinstance(value, float) and np.isnan(value):
            assert np.isnan(strided[key]), key
        else:
            assert strided[key] == value, key
