"""Closed-loop simulation throughput: simulated 15-s scenarios per minute per core.

Builds the test world (tests/sim/world.py: a lane-change expert among a few tracks) in a temporary
folder and runs log replay in one process, non-reactive and reactive. The map is loaded once
(cached per process, as in the runner's workers) before timing.

    .venv/bin/python benchmarks/bench_sim.py [--scenarios 20]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cafe_ad.nuplan.scenario import load_scenario_config  # noqa: E402
from cafe_ad.sim.config import load_sim_config  # noqa: E402
from cafe_ad.sim.planners.log_replay import log_replay_factory  # noqa: E402
from cafe_ad.sim.runner import ScenarioRef, run_scenarios  # noqa: E402
from tests.sim import world  # noqa: E402

PARAMS = Path(__file__).resolve().parents[1] / "params.yaml"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenarios", type=int, default=20)
    args = ap.parse_args()
    cfg, sc = load_sim_config(PARAMS), load_scenario_config(PARAMS)
    with tempfile.TemporaryDirectory() as tmp:
        root = world.write_root(Path(tmp) / "maps")
        spec = world.curvy_expert(400)
        spec.tracks = [world.moving(400, 20.0 + 15.0 * k, 0.5 * world.W + world.W * (k % 2), 5.0) for k in range(10)]
        tokens = world.write_log(Path(tmp) / "bench.db", spec)
        refs = [ScenarioRef(Path(tmp) / "bench.db", tokens[100], "unknown")] * args.scenarios
        for kind in ("nonreactive", "reactive"):
            kw = dict(config=cfg, scenario_cfg=sc, maps_root=root, maps_version="nuplan-maps-v1.0", progress=False)
            run_scenarios(refs[:1], log_replay_factory(cfg.log_replay), kind, 1, **kw)  # warm: map cache
            start = time.perf_counter()
            res = run_scenarios(refs, log_replay_factory(cfg.log_replay), kind, 1, **kw)
            wall = time.perf_counter() - start
            assert all(r.status == "ok" for r in res), res[0].error
            steps = len(res[0].history)
            print(
                f"log replay, {kind:11s}: {len(refs)} scenarios x {steps} steps in {wall:.2f} s -> "
                f"{60.0 * len(refs) / wall:.1f} scenarios/min/core ({1e3 * wall / len(refs) / steps:.2f} ms/step)"
            )


if __name__ == "__main__":
    main()
