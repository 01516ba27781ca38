"""Evaluate-stage throughput on the synthetic world: 15-s scenarios per minute per core.

Runs log_replay, idm and pdm_closed through the real runner (``run_scenarios`` with the stage's
planner factories and ``MetricsEvaluator``, i.e. simulation + nuPlan metrics, as the evaluate
stage does) in one process, non-reactive and reactive. Scenarios are anchored every 15 s in the
logs of a synthetic root: ``--root`` (a synth-stage output), else ``data.synthetic_root`` when it
exists, else one 90-s log synthesized in a temporary folder. Per core = process CPU time (the
figure does not depend on other load on the machine); wall time is printed beside it.
Targets: log_replay 60, idm 60, pdm_closed 15 scenarios/min/core.

    .venv/bin/python benchmarks/bench_evaluate.py [--root data/nuplan] [--scenarios 6]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cafe_ad.config import load_section, read_yaml  # noqa: E402
from cafe_ad.nuplan.log_reader import LogDB  # noqa: E402
from cafe_ad.nuplan.roots import DataConfig, resolve_roots  # noqa: E402
from cafe_ad.nuplan.scenario import load_scenario_config  # noqa: E402
from cafe_ad.sim.config import load_sim_config  # noqa: E402
from cafe_ad.sim.evaluation import build_planner_factory  # noqa: E402
from cafe_ad.sim.metrics.config import MetricsConfig  # noqa: E402
from cafe_ad.sim.results import MetricsEvaluator  # noqa: E402
from cafe_ad.sim.runner import ScenarioRef, run_scenarios  # noqa: E402

PARAMS = Path(__file__).resolve().parents[1] / "params.yaml"
TARGETS = {"log_replay": 60.0, "idm": 60.0, "pdm_closed": 15.0}  # scenarios / min / core
SPACING_S, LEAD_S, WINDOW_S = 15.0, 3.0, 15.0  # anchors every 15 s, window [-3, +12] s
TEMP_LOG_S = 90.0


def _synthesize(root: Path) -> None:
    from cafe_ad.synth.config import synth_config_from_mapping
    from cafe_ad.synth.generator import generate

    cfg = synth_config_from_mapping(read_yaml(PARAMS)["synth"], source=str(PARAMS))
    generate(root, dataclasses.replace(cfg, logs=1, log_duration_s=TEMP_LOG_S), workers=1, progress=False)


def anchors(dbs: list[Path], n: int) -> list[ScenarioRef]:
    """Up to n scenarios: lidar_pc tokens every SPACING_S whose whole window lies in the log."""
    refs = []
    for db in dbs:
        with LogDB(db) as log:
            ego = log.ego_poses_all()
        t = (np.asarray(ego.timestamp_us) - ego.timestamp_us[0]) * 1e-6
        for a in np.arange(LEAD_S, t[-1] - (WINDOW_S - LEAD_S), SPACING_S):
            refs.append(ScenarioRef(db, str(ego.token[int(np.searchsorted(t, a))]), "unknown"))
    return refs[:n]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--root", type=Path, default=None, help="synthetic nuPlan root (maps/, nuplan-v1.1/)")
    ap.add_argument("--scenarios", type=int, default=6, help="scenarios per planner and observation")
    ap.add_argument("--planners", nargs="+", default=list(TARGETS))
    args = ap.parse_args()
    data = load_section(DataConfig, "data", PARAMS)
    with tempfile.TemporaryDirectory() as tmp:
        root = args.root or (Path(data.synthetic_root) if Path(data.synthetic_root).exists() else None)
        if root is None:
            root = Path(tmp) / "nuplan"
            print(f"synthesizing one {TEMP_LOG_S:.0f}-s log in {root} ...", flush=True)
            _synthesize(root)
        roots = resolve_roots(dataclasses.replace(data, nuplan_root=None, synthetic_root=str(root)), env={})
        refs = anchors(list(roots.db_files), args.scenarios)
        kw = dict(
            config=load_sim_config(PARAMS),
            scenario_cfg=load_scenario_config(PARAMS),
            maps_root=roots.maps_root,
            maps_version=data.maps_version,
            progress=False,
            on_history=MetricsEvaluator(load_section(MetricsConfig, "metrics", PARAMS)),
            keep_history=False,
        )
        print(f"root {root}: {len(refs)} scenarios of {WINDOW_S:.0f} s")
        for planner in args.planners:
            factory = build_planner_factory(planner, PARAMS)
            for kind in ("nonreactive", "reactive"):
                run_scenarios(refs[:1], factory, kind, 1, **kw)  # warm: map cache, imports
                cpu, wall = time.process_time(), time.perf_counter()
                res = run_scenarios(refs, factory, kind, 1, **kw)
                cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
                failed = [r for r in res if r.status != "ok"]
                score = np.mean([0.0 if r.output is None else r.output["score"] for r in res])
                target = TARGETS.get(planner)
                print(
                    f"{planner:10s} {kind:11s}: {len(res)} scenarios, {cpu:6.1f} s CPU ({wall:6.1f} s wall) -> "
                    f"{60.0 * len(res) / cpu:6.1f} scenarios/min/core"
                    + (f" (target {target:.0f})" if target else "")
                    + f"; mean score {score:.3f}, {len(failed)} failed",
                    flush=True,
                )
                for r in failed[:1]:
                    print(r.error)


if __name__ == "__main__":
    main()
