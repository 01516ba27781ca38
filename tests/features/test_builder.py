"""The feature builder on a known world (tests/support/feature_world.py)."""

from __future__ import annotations

import numpy as np
import pytest

from cafe_ad.features.builder import build_log_samples
from cafe_ad.features.containers import AgentCategory, PolygonType, StateIndex, StaticCategory
from cafe_ad.nuplan.schema import TrafficLightStatusType
from tests.support.feature_world import CONE_X, EGO_SPEED, EGO_X0, LEAD_GAP, W, feature_config, split_rows, write_log

CURRENT = 60  # 20 Hz log frame of the sample (3 s in)


@pytest.fixture(scope="module")
def built(tmp_path_factory, world_map):
    path = tmp_path_factory.mktemp("logs") / "log-a.db"
    tokens = write_log(path)
    cfg = feature_config()
    samples, failures = build_log_samples(path, split_rows("log-a", [tokens[CURRENT]]), lambda _: world_map, cfg)
    assert failures == []
    return samples[0], cfg


def test_ego_state_and_frame(built):
    s, cfg = built
    ego_x = EGO_X0 + EGO_SPEED * CURRENT * 0.05
    assert s.meta.origin_x == pytest.approx(664_000.0 + ego_x)
    assert s.current_state[StateIndex.V_LONG] == pytest.approx(EGO_SPEED)
    assert s.current_state[[StateIndex.X, StateIndex.Y, StateIndex.YAW, StateIndex.YAW_RATE]].tolist() == [0] * 4
    np.testing.assert_allclose(s.agents.position[0, cfg.history_steps], [0.0, 0.0], atol=1e-5)
    # 10 Hz: the ego moved 0.5 m per feature frame
    np.testing.assert_allclose(s.agents.position[0, cfg.history_steps + 1], [EGO_SPEED / 10, 0.0], atol=1e-4)


def test_agents_nearest_first_and_radius(built):
    s, cfg = built
    cats = s.agents.category.tolist()
    # the pedestrian (x 40, ~5.5 m away) is nearer than the lead car (10 m); the far car is excluded
    assert cats == [AgentCategory.EGO, AgentCategory.PEDESTRIAN, AgentCategory.VEHICLE]
    d = np.linalg.norm(s.agents.position[1:, cfg.history_steps], axis=1)
    assert np.all(np.diff(d) >= 0)
    s = type(s)(**{**s.__dict__, "agents": type(s.agents)(**{k: v[[0, 2, 1]] for k, v in s.agents.__dict__.items()})})
    np.testing.assert_allclose(s.agents.position[1, cfg.history_steps], [LEAD_GAP, 0.0], atol=1e-4)
    np.testing.assert_allclose(s.agents.velocity[1, cfg.history_steps], [EGO_SPEED, 0.0], atol=1e-4)
    np.testing.assert_allclose(s.agents.shape[1, cfg.history_steps], [2.0, 4.5])
    # the lead car moves 0.5 m per frame: target dx = 0.5 * k
    np.testing.assert_allclose(s.agents.target[1, :10, 0], 0.5 * np.arange(1, 11), atol=1e-4)
    # the log ends at frame 199: future frames beyond it are invalid and their targets 0
    last_ok = (199 - CURRENT) // 2
    assert s.agents.valid_mask[1, : cfg.history_steps + 1 + last_ok].all()
    assert not s.agents.valid_mask[1, cfg.history_steps + 1 + last_ok :].any()
    assert np.all(s.agents.target[1, last_ok:] == 0)


def test_map_polygons(built):
    s, cfg = built
    ids = s.map.polygon_id.tolist()
    assert ids == [1, 2, 3, 4, 10, 11, 600]  # crosswalk 600 at x 150..154: 115..119 m ahead
    cw = ids.index(600)
    assert s.map.polygon_type[cw] == PolygonType.CROSSWALK and not s.map.polygon_on_route[cw]
    # its minimum rectangle is 4 m x 7 m: the midline runs along the long (y) edges, at x = 152
    np.testing.assert_allclose(s.map.point_position[cw, 0, :, 0], 152.0 - 35.0, atol=1e-4)
    np.testing.assert_allclose(np.abs(s.map.point_position[cw, 1:, :, 0] - 117.0), 2.0, atol=1e-4)
    lane1 = ids.index(1)
    assert s.map.polygon_type[lane1] == PolygonType.LANE and s.map.polygon_on_route[:cw].all()
    assert s.map.polygon_tl_status[ids.index(10)] == TrafficLightStatusType.RED
    assert s.map.polygon_tl_status[ids.index(11)] == TrafficLightStatusType.UNKNOWN
    assert s.map.polygon_speed_limit[lane1] == pytest.approx(15.0) and not s.map.polygon_has_speed_limit[ids.index(2)]
    # lane 1 centreline at y = 0 in the ego frame, left boundary at +W/2, right at -W/2, all heading +x
    np.testing.assert_allclose(
        s.map.point_position[lane1, :, :, 1], np.array([[0], [W / 2], [-W / 2]]) * np.ones(20), atol=1e-4
    )
    np.testing.assert_allclose(s.map.point_orientation[lane1], 0.0, atol=1e-6)
    assert s.map.valid_mask[lane1].all()


def test_static_and_reference_line_and_causal(built):
    s, cfg = built
    ego_x = EGO_X0 + EGO_SPEED * CURRENT * 0.05
    assert s.static_objects.category.tolist() == [StaticCategory.TRAFFIC_CONE]
    np.testing.assert_allclose(s.static_objects.position[0], [CONE_X - ego_x, 0.0], atol=1e-4)
    assert s.reference_lines.position.shape[0] == 1 and s.reference_lines.valid_mask[0].all()
    np.testing.assert_allclose(s.reference_lines.position[0, :, 1], 0.0, atol=1e-4)
    np.testing.assert_allclose(s.reference_lines.position[0, :5, 0], np.arange(5.0), atol=1e-4)
    # expert at t = 1..K s: arc = 5 m per s, lateral 0
    proj = s.reference_lines.future_projection[0]
    np.testing.assert_allclose(proj[:4, 0], EGO_SPEED * np.arange(1, 5), atol=1e-3)
    np.testing.assert_allclose(proj[:, 1], 0.0, atol=1e-4)
    assert s.causal.leading_agent_mask.tolist() == [False, False, True]  # rows: ego, pedestrian, lead
    assert s.causal.leading_distance[2] == pytest.approx(LEAD_GAP, abs=1e-3)
    # ego reaches the lead car's position 2 s (20 frames) after it
    assert s.causal.interaction_label[2] == 20
    # the red connector 10 starts at x 100: within the 60 m lookahead from x 35? no (65 m)
    assert not s.causal.ego_care_red_light_mask.any()
    fp = s.causal.free_path_points
    assert len(fp) and np.all(fp[:, 0] >= EGO_SPEED**2 / 8 + 3 - 1e-4) and np.all(fp[:, 0] <= LEAD_GAP - 3 + 1e-4)


def test_red_light_flag_when_near(tmp_path, world_map, built):
    path = tmp_path / "log-b.db"
    tokens = write_log(path, n_frames=400)
    cfg = feature_config()
    # frame 300: ego at x = 95, connector 10 (red) 5 m ahead on the ego path
    samples, _ = build_log_samples(path, split_rows("log-b", [tokens[300]]), lambda _: world_map, cfg)
    s = samples[0]
    red = s.causal.ego_care_red_light_mask
    assert s.map.polygon_id[red].tolist() == [10]


def test_unknown_token_fails_alone(tmp_path, world_map, built):
    path = tmp_path / "log-c.db"
    tokens = write_log(path, n_frames=60)
    rows = split_rows("log-c", [tokens[30], "ab" * 8, tokens[31]])
    samples, failures = build_log_samples(path, rows, lambda _: world_map, feature_config())
    assert [s.meta.token for s in samples] == [tokens[30], tokens[31]]
    assert [f.token for f in failures] == ["ab" * 8] and "KeyError" in failures[0].reason


def test_cost_map_signed_distance(tmp_path, world_map, built):
    path = tmp_path / "log-d.db"
    tokens = write_log(path, n_frames=60)
    cfg = feature_config(cost_map={**feature_config().cost_map.__dict__, "size_px": 100, "enabled": True})
    s = build_log_samples(path, split_rows("log-d", [tokens[30]]), lambda _: world_map, cfg)[0][0]
    g, res = s.cost_map, cfg.cost_map.resolution_m
    assert g.shape == (100, 100)
    col = 50  # x = +0.1 m, the ego: road spans y 0..7 m globally = -1.75..5.25 in the ego frame
    y = (np.arange(100) + 0.5) * res - 10.0
    on_road = (y > -1.75 + res) & (y < 5.25 - res)
    assert np.all(g[on_road, col] > 0) and np.all(g[(y < -1.75 - res) | (y > 5.25 + res), col] < 0)
    # 0.1 m above the ego the nearest edge is the road's right edge, 1.85 m away
    assert g[50, col] == pytest.approx(1.85, abs=2 * res)
