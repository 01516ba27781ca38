"""Planner throughput: simulated 15-s scenarios per minute per core (IDM >= 60, PDM-Closed >= 15,
the small learned model >= 10, hybrid reported).

The runner needs a log-backed scenario; this bench uses the planner tests' two-lane road with a
stopped car ahead (``tests/sim/planner_world``) and the same planner -> two-stage controller loop
as ``planner_world.closed_loop``, except that the controller and its params are built once before
timing (as the runner does per worker), so the figure is planner + controller step only. It times
``--steps`` iterations per planner, ``--repeats`` times, and extrapolates the median to the 149
planner calls of a 15-s scenario. One torch thread, one process.

    PYTHONPATH=. .venv/bin/python benchmarks/bench_planners.py [--steps 40] [--repeats 3] [--only idm,pdm_closed]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch

from cafe_ad.model.config import load_model_config
from cafe_ad.model.planner_model import CafeModel
from cafe_ad.model.variants import CAFE
from cafe_ad.sim.config import load_sim_config
from cafe_ad.sim.controller import TwoStageController
from cafe_ad.sim.planner import PlannerInitialization, PlannerInput, SimulationIteration
from cafe_ad.sim.planners import planner_factory
from cafe_ad.sim.simulator import step_ego
from cafe_ad.sim.state import EgoStateArray
from tests.sim.planner_world import ROUTE, STEP_US, ego_at, lights, objects, planner_cfg, world_api
from tests.support.feature_world import PARAMS

CALLS_PER_SCENARIO = 149  # 15 s at 0.1 s, closed-loop §3
HISTORY_FRAMES = 22  # 2.0 s + 0.1 s rolling buffer, closed-loop §3
TARGETS = {"idm": 60.0, "pdm_closed": 15.0, "learned": 10.0, "hybrid": None}


def timed_loop(planner, api, controller: TwoStageController, steps: int) -> float:
    """Seconds for ``steps`` planner calls + controller steps (planner_world.closed_loop's loop)."""
    planner.initialize(PlannerInitialization(api, ROUTE, None))
    hist_ego = ego_at(20.0, 8.0, n=21, time_us=2_000_000)
    obs = objects([90.0])
    hist_obs = tuple(obs for _ in np.atleast_1d(hist_ego.time_us))
    start = time.perf_counter()
    for i in range(steps):
        now = int(hist_ego.time_us[-1])
        traj = planner.compute_trajectory(
            PlannerInput(SimulationIteration(i, now), hist_ego, hist_obs, lights(False, now))
        )
        nxt = step_ego(controller, hist_ego[-1], traj, now, now + STEP_US)
        hist_ego = EgoStateArray.concat([hist_ego, nxt])[-HISTORY_FRAMES:]
        hist_obs = (hist_obs + (obs,))[-HISTORY_FRAMES:]
    return time.perf_counter() - start


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--only", default=",".join(TARGETS))
    args = ap.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    api = world_api()
    sim_cfg = load_sim_config(PARAMS)
    controller = TwoStageController(sim_cfg.lqr, sim_cfg.bicycle)
    model = CafeModel(load_model_config(PARAMS), 4, CAFE).eval()
    for name in args.only.split(","):
        target = TARGETS[name]
        make = planner_factory(name, planner_cfg(), sim_cfg, model)
        timed_loop(make(None), api, controller, 2)  # warm-up: map caches, lazy imports
        runs = [timed_loop(make(None), api, controller, args.steps) / args.steps for _ in range(args.repeats)]
        per_call = statistics.median(runs)
        per_min = 60.0 / (per_call * CALLS_PER_SCENARIO)
        goal = f"target >= {target:.0f}" if target else "no target"
        spread = f"[{min(runs) * 1e3:.1f}-{max(runs) * 1e3:.1f}]"
        print(f"{name:11s} {per_call * 1e3:7.1f} ms/call {spread:>13s} -> {per_min:6.1f} scenarios/min/core ({goal})")


if __name__ == "__main__":
    main()
