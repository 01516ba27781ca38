"""Planner throughput: simulated 15-s scenarios per minute per core (IDM >= 60, PDM-Closed >= 15,
the small learned model >= 10, hybrid reported).

The runner needs a log-backed scenario; this bench uses the planner tests' two-lane road with a
stopped car ahead and the same planner -> two-stage controller loop (``tests/sim/planner_world``),
times ``--steps`` iterations per planner (planner + controller step) and extrapolates to the 149
planner calls of a 15-s scenario. One torch thread, one process.

    PYTHONPATH=. .venv/bin/python benchmarks/bench_planners.py [--steps 40]
"""

from __future__ import annotations

import argparse
import time

import torch

from cafe_ad.model.config import load_model_config
from cafe_ad.model.planner_model import CafeModel
from cafe_ad.model.variants import CAFE
from cafe_ad.sim.config import load_sim_config
from cafe_ad.sim.planners import planner_factory
from tests.features.conftest import PARAMS
from tests.sim.planner_world import closed_loop, ego_at, objects, planner_cfg, world_api

CALLS_PER_SCENARIO = 149  # 15 s at 0.1 s, closed-loop §3
TARGETS = {"idm": 60.0, "pdm_closed": 15.0, "learned": 10.0, "hybrid": None}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=40)
    args = ap.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    api = world_api()
    model = CafeModel(load_model_config(PARAMS), 4, CAFE).eval()
    for name, target in TARGETS.items():
        planner = planner_factory(name, planner_cfg(), load_sim_config(PARAMS), model)(None)
        closed_loop(planner, api, ego_at(20.0, 8.0, n=21, time_us=2_000_000), lambda t: objects([90.0]), False, 2)
        start = time.perf_counter()
        closed_loop(planner, api, ego_at(20.0, 8.0, n=21, time_us=2_000_000), lambda t: objects([90.0]), False,
                    args.steps)
        per_call = (time.perf_counter() - start) / args.steps
        per_min = 60.0 / (per_call * CALLS_PER_SCENARIO)
        goal = f"target >= {target:.0f}" if target else "no target"
        print(f"{name:11s} {per_call * 1e3:7.1f} ms/call -> {per_min:6.1f} scenarios/min/core ({goal})")


if __name__ == "__main__":
    main()
