"""Shared helpers of the planner tests: the feature tests' two-lane road (route 100 -> 300 -> 200,
connector 10 with a traffic light), observations, and a mini closed loop (planner + controller)."""

from __future__ import annotations

import numpy as np

from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.nuplan.schema import TrackedObjectType
from cafe_ad.sim.config import load_sim_config
from cafe_ad.sim.controller import TwoStageController
from cafe_ad.sim.planner import Planner, PlannerInitialization, PlannerInput, SimulationIteration
from cafe_ad.sim.planners.config import load_planner_config
from cafe_ad.sim.simulator import step_ego
from cafe_ad.sim.state import EgoStateArray, Observation, TrafficLightFrame
from tests.support.feature_world import OX, OY, PARAMS, W, build_map

ROUTE = ("100", "300", "200")
LANE1_Y = OY + 0.5 * W
STEP_US = 100_000


def world_api() -> MapAPI:
    return MapAPI(build_map())


def planner_cfg():
    return load_planner_config(PARAMS)


def controller() -> TwoStageController:
    sc = load_sim_config(PARAMS)
    return TwoStageController(sc.lqr, sc.bicycle)


def ego_at(x_local: float, speed: float, y: float = LANE1_Y, n: int = 1, time_us: int = 0) -> EgoStateArray:
    """n history frames ending at (OX + x_local, y), driving +x at ``speed``."""
    t = time_us + STEP_US * (np.arange(n) - (n - 1))
    x = OX + x_local + speed * (t - time_us) * 1e-6
    return EgoStateArray.build(t, x, y, 0.0, speed)


def objects(xs_local, ys=None, speeds=None, types=None, time_us: int = 0) -> Observation:
    """Boxes (4.5 x 2.0 vehicles unless typed) heading +x at the given speeds."""
    n = len(xs_local)
    ys = np.full(n, LANE1_Y) if ys is None else np.asarray(ys, float)
    speeds = np.zeros(n) if speeds is None else np.asarray(speeds, float)
    types = [TrackedObjectType.VEHICLE] * n if types is None else types
    length = np.array([4.5 if t == TrackedObjectType.VEHICLE else 0.5 for t in types])
    return Observation(
        time_us,
        np.array([f"t{i}" for i in range(n)], dtype=object),
        np.array([int(t) for t in types], dtype=np.int8),
        OX + np.asarray(xs_local, float),
        ys,
        np.zeros(n),
        length,
        np.where(length > 1, 2.0, 0.5),
        np.ones(n),
        speeds,
        np.zeros(n),
    )


def lights(red: bool, time_us: int = 0) -> TrafficLightFrame:
    return TrafficLightFrame(time_us, np.array(["10"], dtype=object), np.array([2 if red else 0], dtype=np.int8))


def closed_loop(planner: Planner, api: MapAPI, ego: EgoStateArray, obs_at, red: bool, steps: int) -> EgoStateArray:
    """Run ``steps`` iterations: planner -> controller; ``obs_at(time_us)`` gives the objects."""
    planner.initialize(PlannerInitialization(api, ROUTE, None))
    ctl = controller()
    hist_ego = ego
    hist_obs = tuple(obs_at(int(t)) for t in np.atleast_1d(ego.time_us))
    out = [hist_ego[-1]]
    for i in range(steps):
        now = int(hist_ego.time_us[-1])
        inp = PlannerInput(SimulationIteration(i, now), hist_ego, hist_obs, lights(red, now))
        traj = planner.compute_trajectory(inp)
        nxt = step_ego(ctl, hist_ego[-1], traj, now, now + STEP_US)
        hist_ego = EgoStateArray.concat([hist_ego, nxt])[-22:]
        hist_obs = (hist_obs + (obs_at(now + STEP_US),))[-22:]
        out.append(nxt)
    return EgoStateArray.concat(out)
