"""Compact histories: what the evaluate stage stores is the simulation, to float32 precision."""

from __future__ import annotations

import numpy as np

from cafe_ad.sim.history_store import HistoryConfig, HistoryRecorder, history_path, load_history
from cafe_ad.sim.planners.log_replay import log_replay_factory
from cafe_ad.sim.runner import STATUS_OK, ScenarioRef, run_scenarios
from tests.sim import world
from tests.sim.test_simulator import ANCHOR, N_FRAMES

STRIDE = 5


def _frames(history) -> dict:
    return {"frames": len(history)}


def _recorded(tmp_path, sim_cfg, scenario_cfg, maps_root, workers, types=("changing_lane",)):
    """Log replay of the curvy log, once per scenario type, recorded under tmp_path/hist."""
    tokens = world.write_log(tmp_path / "curvy.db", world.curvy_expert(N_FRAMES))
    refs = [ScenarioRef(tmp_path / "curvy.db", tokens[ANCHOR], t) for t in types]
    recorder = HistoryRecorder(
        _frames, tmp_path / "hist", "replay", HistoryConfig(out_dir="unused", trajectory_stride=STRIDE)
    )
    results = run_scenarios(
        refs,
        log_replay_factory(sim_cfg.log_replay),
        "nonreactive",
        workers,
        progress=False,
        config=sim_cfg,
        scenario_cfg=scenario_cfg,
        maps_root=maps_root,
        maps_version="nuplan-maps-v1.0",
        on_history=recorder,
        keep_history=True,
    )
    assert all(r.status == STATUS_OK for r in results), [r.error for r in results]
    return refs[0], results[0]


def test_stored_history_matches_the_simulation(tmp_path, sim_cfg, scenario_cfg, maps_root):
    ref, res = _recorded(tmp_path, sim_cfg, scenario_cfg, maps_root, workers=1)
    h = res.history
    stored = load_history(history_path(tmp_path / "hist", "replay", "nonreactive", ref.token, ref.scenario_type))
    assert res.output == {"frames": len(h)}  # the wrapped evaluator's output passes through
    assert (stored.token, stored.scenario_type, stored.observation_kind) == (ref.token, "changing_lane", "nonreactive")
    assert stored.planner_name == h.planner_name and stored.map_name == h.meta.map_name
    np.testing.assert_array_equal(stored.time_us, h.time_us)
    np.testing.assert_allclose(stored.ego_x, h.ego.x, atol=1e-2)
    np.testing.assert_allclose(stored.expert_y, h.expert.y, atol=1e-2)
    assert len(stored.expert_x) == len(h.expert)
    first = h.trajectories[0]
    k = len(np.asarray(first.x)[::STRIDE])
    np.testing.assert_allclose(stored.plan_x[0, :k], np.asarray(first.x)[::STRIDE], atol=1e-2)
    tracks = h.tracks()
    assert stored.track_valid.shape == tracks.valid.shape
    np.testing.assert_array_equal(stored.track_valid, tracks.valid)
    np.testing.assert_allclose(stored.track_x, tracks.x, atol=1e-2)  # NaN where not valid, on both sides
    assert len(stored.light_frame) == sum(len(f) for f in h.traffic_lights)
    assert tuple(stored.route_roadblock_ids) == h.route_roadblock_ids


def test_histories_are_written_from_worker_processes(tmp_path, sim_cfg, scenario_cfg, maps_root):
    types = ("changing_lane", "following_lane")  # two scenarios: the runner uses its process pool
    ref, _ = _recorded(tmp_path, sim_cfg, scenario_cfg, maps_root, workers=2, types=types)
    for t in types:
        assert history_path(tmp_path / "hist", "replay", "nonreactive", ref.token, t).is_file()
