"""The learned planners' no-reference-line fallback follows the lane graph, also through a turn."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from cafe_ad.geometry import wrap_angle
from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.sim.planners.lane_follow import lane_follow_trajectory, straight_trajectory
from cafe_ad.sim.planners.path import PathArray
from cafe_ad.synth.town import SITES, build_town, load_town_config
from cafe_ad.synth.town.to_map import network_to_map
from tests.support.feature_world import PARAMS

LOCATION = "us-pa-pittsburgh-hazelwood"
MIN_TURN_RAD = 1.2  # a left / right turn connector changes heading by about pi/2
ON_LANE_M = 0.05  # poses lie on the chained centrelines (linear interpolation of 1 m samples)
N_STEPS, DT_S = 80, 0.1


@pytest.fixture(scope="module")
def api() -> MapAPI:
    cfg = dataclasses.replace(load_town_config(PARAMS), nodes_x=3, nodes_y=3)
    net = build_town(LOCATION, seed=2, config=cfg)
    return MapAPI(network_to_map(net, SITES[LOCATION].map.version))


def _turn(api: MapAPI) -> tuple[str, str, str]:
    """(lane, turning connector, exit lane): the first connector turning by > MIN_TURN_RAD."""
    for cid in api.lane_connector_ids:
        c = api.lane_connector(cid)
        h = PathArray.from_points(c.centerline).heading
        if abs(float(wrap_angle(h[-1] - h[0]))) > MIN_TURN_RAD and c.predecessors and c.successors:
            return c.predecessors[0], cid, c.successors[0]
    raise AssertionError("the town has no turning connector")


def _ego_before(api: MapAPI, lane_id: str, back_m: float, speed: float) -> SimpleNamespace:
    path = PathArray.from_points(api.lane(lane_id).centerline)
    x, y, h = path.interpolate(np.array(max(path.length - back_m, 0.0)))
    return SimpleNamespace(x=float(x), y=float(y), heading=float(h), vx=speed)


def _distance_to(points: np.ndarray, path: PathArray) -> np.ndarray:
    s = path.project(points)
    x, y, _ = path.interpolate(s)
    return np.hypot(points[:, 0] - x, points[:, 1] - y)


def test_the_fallback_follows_the_turning_connector(api):
    lane, conn, exit_lane = _turn(api)
    ego = _ego_before(api, lane, 5.0, 6.0)  # 48 m in 8 s: through the turn into the exit lane
    route = frozenset({lane, conn, exit_lane})
    traj = lane_follow_trajectory(api, ego, route, N_STEPS, DT_S, np.pi / 2, 15)
    chain = PathArray.from_points(
        np.concatenate([api.lane_or_connector(i).centerline for i in (lane, conn, exit_lane)])
    )
    pts = np.stack([traj.x, traj.y], axis=1)
    assert len(traj) == N_STEPS + 1 and pts[0] == pytest.approx([ego.x, ego.y])
    assert _distance_to(pts, chain).max() < ON_LANE_M
    # it turned with the connector, and its heading follows the path's
    assert abs(float(wrap_angle(traj.heading[-1] - ego.heading))) > MIN_TURN_RAD
    step = np.hypot(np.diff(traj.x), np.diff(traj.y))
    # constant speed along the path (a chord of the 1 m-sampled curve is a little shorter)
    assert step == pytest.approx(np.full(N_STEPS, ego.vx * DT_S), abs=2e-3)
    # the old straight-line fallback leaves the lane graph here
    straight = straight_trajectory(ego, N_STEPS, DT_S)
    assert _distance_to(np.stack([straight.x, straight.y], 1), chain).max() > 5.0


def test_a_standing_ego_stays_and_no_fitting_lane_means_straight(api):
    lane, _, _ = _turn(api)
    ego = _ego_before(api, lane, 20.0, 0.0)
    traj = lane_follow_trajectory(api, ego, frozenset(), N_STEPS, DT_S, np.pi / 2, 15)
    assert np.allclose(traj.x, ego.x, atol=1e-6) and np.allclose(traj.y, ego.y, atol=1e-6)
    # a heading bound no lane meets (0 rad): the straight line is all that is left
    moving = _ego_before(api, lane, 20.0, 5.0)
    got, ref = (
        lane_follow_trajectory(api, moving, frozenset(), N_STEPS, DT_S, 0.0, 15),
        straight_trajectory(moving, N_STEPS, DT_S),
    )
    assert np.allclose(got.x, ref.x) and np.allclose(got.y, ref.y) and np.allclose(got.heading, ref.heading)
