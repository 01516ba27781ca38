"""PDM-Closed: proposals, forecast, scorer, emergency brake and the planner in closed loop."""

from __future__ import annotations

import numpy as np
import pytest

from cafe_ad.geometry import Corner, box_corners, boxes_overlap, corner_polygons
from cafe_ad.nuplan.schema import TrackedObjectType
from cafe_ad.nuplan.vehicle import PACIFICA
from cafe_ad.sim.planners.pdm.centerline import pdm_centerline
from cafe_ad.sim.planners.pdm.emergency import pdm_brake_needed
from cafe_ad.sim.planners.pdm.forecast import constant_velocity_forecast
from cafe_ad.sim.planners.pdm.map_index import DrivableIndex
from cafe_ad.sim.planners.pdm.planner import PdmClosedPlanner, prepare_forecast
from cafe_ad.sim.planners.pdm.proposals import generate_proposals
from cafe_ad.sim.planners.pdm.scorer import Multiplier, score_proposals
from cafe_ad.sim.planners.route import RouteLanes
from cafe_ad.sim.state import EgoStateArray
from tests.sim.planner_world import LANE1_Y, ROUTE, closed_loop, controller, ego_at, objects, planner_cfg, world_api
from tests.support.feature_world import OX, OY, W


@pytest.fixture(scope="module")
def api():
    return world_api()


def _setup(api, ego, obs):
    cfg = planner_cfg().pdm
    route = RouteLanes.build(api, ROUTE)
    rear = np.array([float(ego.x), float(ego.y)])
    center, lanes = pdm_centerline(api, route, rear, float(ego.heading), cfg.lookahead_roadblocks)
    cx, cy, _ = ego.center()
    fc = prepare_forecast(constant_velocity_forecast(obs, np.array([float(cx), float(cy)]), [], cfg.forecast), ego)
    index = DrivableIndex(api)
    return cfg, route, center, lanes, fc, index


def test_boxes_overlap_matches_shapely():
    rng = np.random.default_rng(0)
    a = box_corners(rng.uniform(0, 10, 200), rng.uniform(0, 10, 200), rng.uniform(-3, 3, 200), 2.0, 1.0, 1.0)
    b = box_corners(rng.uniform(0, 10, 200), rng.uniform(0, 10, 200), rng.uniform(-3, 3, 200), 1.5, 1.5, 0.5)
    import shapely

    assert np.array_equal(boxes_overlap(a, b), shapely.intersects(corner_polygons(a), corner_polygons(b)))


def test_boxes_overlap_broadcasts_and_front_edges_match_shapely():
    import shapely

    from cafe_ad.sim.planners.boxes import front_edges

    rng = np.random.default_rng(1)
    ego = box_corners(
        rng.uniform(0, 8, (5, 7, 1)), rng.uniform(0, 8, (5, 7, 1)), rng.uniform(-3, 3, (5, 7, 1)), 3.9, 1.1, 1.0
    )
    obj = box_corners(
        rng.uniform(0, 8, (1, 7, 4)), rng.uniform(0, 8, (1, 7, 4)), rng.uniform(-3, 3, (1, 7, 4)), 1.0, 1.0, 0.4
    )
    got = boxes_overlap(ego, obj)
    assert got.shape == (5, 7, 4) and got.any() and not got.all()
    want = shapely.intersects(corner_polygons(ego), corner_polygons(obj))
    assert np.array_equal(got, want)
    edge = front_edges(ego)  # degenerate boxes: the segment FL-FR
    fl, fr = ego[..., Corner.FRONT_LEFT, :], ego[..., Corner.FRONT_RIGHT, :]
    lines = shapely.linestrings(np.stack([fl, fr], axis=-2))
    assert np.array_equal(boxes_overlap(edge, obj), shapely.intersects(lines, corner_polygons(obj)))


def test_centerline_and_proposal_shapes(api):
    ego = ego_at(20.0, 8.0)[-1]
    cfg, route, center, lanes, fc, _ = _setup(api, ego, objects([60.0]))
    assert lanes == ["1", "10", "3"]
    props, _ = generate_proposals(center, np.array([float(ego.x), float(ego.y)]), 8.0, 15.0, fc, cfg)
    P, T = len(cfg.lateral_offsets_m) * len(cfg.speed_fractions), cfg.proposal_steps + 1
    assert len(props) == P == 15
    assert props.x.shape == props.progress.shape == (P, T) and props.time_s.shape == (T,)
    # paths are the centreline and its +-1 m offsets; rear axle rides on them
    assert np.allclose(props.y[:, 5] - OY, np.repeat(0.5 * W + np.array(cfg.lateral_offsets_m), 5), atol=1e-6)
    # quirk: every moving proposal brakes at -b in the first step
    assert np.allclose(props.accel[:, 0], -cfg.idm.decel_max_mps2)
    assert np.array_equal(np.tile(np.array(cfg.speed_fractions) * 15.0, 3), props.target_speed)


def test_forecast_constant_velocity_and_caps(api):
    cfg = planner_cfg().pdm.forecast
    obs = objects([30.0, 200.0], speeds=[5.0, 5.0])
    fc = constant_velocity_forecast(obs, np.array([OX + 20.0, LANE1_Y]), [], cfg)
    assert fc.num_objects == 1  # the car 180 m away is outside the 50 m radius
    assert len(fc.time_s) == 41 and fc.x[-1, 0] - fc.x[0, 0] == pytest.approx(5.0 * 8.0)


def test_scorer_zero_for_stopped_car_hit_and_prefers_in_lane(api):
    ego = ego_at(20.0, 8.0)[-1]
    cfg, route, center, _, fc, index = _setup(api, ego, objects([36.0]))
    # constructed candidates: straight at 8 m/s in lane (hits the car at x=36), a lane-1 stop, and
    # the same stop 2 m to the right (half off the road)
    t = np.arange(41) * 0.1
    go = 20.0 + 8.0 * t
    stop = 20.0 + np.minimum(8.0 * t - 2.0 * t**2, 8.0)
    xs = np.stack([go, stop, stop])
    ys = np.stack([np.full(41, LANE1_Y), np.full(41, LANE1_Y), np.full(41, LANE1_Y - 2.0)])
    v = np.stack([np.full(41, 8.0), np.gradient(stop, 0.1), np.gradient(stop, 0.1)])
    states = EgoStateArray.build(np.zeros((3, 41), np.int64), OX + xs, ys, 0.0, v)
    res = score_proposals(states, fc, index, index.route_mask(route.lane_ids), center, 0.1, cfg.scorer)
    assert res.multipliers[0, Multiplier.NO_COLLISION] == 0.0 and res.score[0] == 0.0
    assert np.isfinite(res.collision_time_s[0]) and np.isinf(res.collision_time_s[1])
    assert res.multipliers[2, Multiplier.DRIVABLE_AREA] == 0.0
    assert int(np.argmax(res.score)) == 1 and res.score[1] > 0.5


def test_static_object_hit_scores_half(api):
    ego = ego_at(20.0, 8.0)[-1]
    cone = objects([36.0], types=[TrackedObjectType.TRAFFIC_CONE])
    cfg, route, center, _, fc, index = _setup(api, ego, cone)
    t = np.arange(41) * 0.1
    states = EgoStateArray.build(np.zeros((1, 41), np.int64), OX + 20.0 + 8.0 * t[None], LANE1_Y, 0.0, 8.0)
    res = score_proposals(states, fc, index, index.route_mask(route.lane_ids), center, 0.1, cfg.scorer)
    assert res.multipliers[0, Multiplier.NO_COLLISION] == cfg.scorer.static_collision_score


def test_emergency_brake_condition():
    cfg = planner_cfg().pdm.emergency
    assert pdm_brake_needed(1.5, 4.0, cfg)
    assert not pdm_brake_needed(1.5, 6.0, cfg)  # too fast
    assert not pdm_brake_needed(2.5, 4.0, cfg)  # collision too far away
    assert not pdm_brake_needed(np.inf, 0.0, cfg)


def test_emergency_brake_triggers_in_planner(api):
    # a stopped car 2 m ahead of the bumper at 4 m/s: every proposal hits it within 2 s
    planner = PdmClosedPlanner(planner_cfg().pdm, controller())
    ego = ego_at(20.0, 4.0)
    closed_loop(planner, api, ego, lambda t: objects([20.0 + PACIFICA.front_length + 2.0 + 2.25]), False, 1)
    assert planner.emergency_brakes == 1
    free = PdmClosedPlanner(planner_cfg().pdm, controller())
    closed_loop(free, api, ego, lambda t: objects([]), False, 1)
    assert free.emergency_brakes == 0


def test_pdm_closed_loop_stops_behind_lead_deterministic(api):
    runs = [
        closed_loop(
            PdmClosedPlanner(planner_cfg().pdm, controller()),
            api,
            ego_at(20.0, 8.0),
            lambda t: objects([70.0]),
            False,
            15,
        )
        for _ in range(2)
    ]
    assert np.array_equal(runs[0].x, runs[1].x) and np.array_equal(runs[0].vx, runs[1].vx)
    a = closed_loop(
        PdmClosedPlanner(planner_cfg().pdm, controller()), api, ego_at(20.0, 8.0), lambda t: objects([70.0]), False, 100
    )
    front = a.x - OX + PACIFICA.front_length
    assert front.max() < 70.0 - 2.25  # never reaches the stopped car
    assert a.vx[-1] < 0.3 and np.allclose(a.y, LANE1_Y, atol=0.05)  # stopped, in its lane
