"""Where log replay (the expert) loses points on a synthetic root: every scenario below 100.

    .venv/bin/python benchmarks/log_replay_losses.py [--root data/nuplan] [--scenarios 40]

Scenarios are anchored every 15 s in the root's logs (as ``bench_evaluate.py``). The expert
drives its own logged poses, so each lost point is an artifact of the world (the synthetic
expert's tracking, the replayed agents) or of the metric definitions, never of a planner.
Prints the mean CLS per observation model and, per scenario below 1, the metrics below 1 (and
the at-fault collision type where there is one).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench_evaluate import PARAMS, anchors  # noqa: E402

from cafe_ad.config import load_section  # noqa: E402
from cafe_ad.nuplan.roots import DataConfig, resolve_roots  # noqa: E402
from cafe_ad.nuplan.scenario import load_scenario_config  # noqa: E402
from cafe_ad.sim.config import load_sim_config  # noqa: E402
from cafe_ad.sim.evaluation import build_planner_factory  # noqa: E402
from cafe_ad.sim.metrics.config import MetricsConfig  # noqa: E402
from cafe_ad.sim.results import MetricsEvaluator, results_table, scored_metric_names  # noqa: E402
from cafe_ad.sim.runner import run_scenarios  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, default=Path("data/nuplan"))
    ap.add_argument("--scenarios", type=int, default=40)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    data = load_section(DataConfig, "data", PARAMS)
    roots = resolve_roots(dataclasses.replace(data, nuplan_root=None, synthetic_root=str(args.root)), env={})
    refs = anchors(list(roots.db_files), args.scenarios)
    names = scored_metric_names()
    for observation in ("nonreactive", "reactive"):
        res = run_scenarios(
            refs,
            build_planner_factory("log_replay", PARAMS),
            observation,
            args.workers,
            False,
            config=load_sim_config(PARAMS),
            scenario_cfg=load_scenario_config(PARAMS),
            maps_root=roots.maps_root,
            maps_version=data.maps_version,
            on_history=MetricsEvaluator(load_section(MetricsConfig, "metrics", PARAMS)),
            keep_history=False,
        )
        table = results_table(res, [r.db_path.stem for r in refs], "log_replay", observation, "anchors")
        print(
            f"\nlog replay, {observation}: CLS {100 * table['score'].mean():.2f} over {len(table)} scenarios, "
            f"{int((table['status'] != 'ok').sum())} failed"
        )
        for row in table[table["score"] < 1.0].itertuples():
            lost = {
                n: round(float(getattr(row, n)), 3)
                for n in names
                if not np.isnan(getattr(row, n)) and getattr(row, n) < 1.0
            }
            print(f"  {row.log_name} {row.token}: score {100 * row.score:.1f}; below 1: {lost}")


if __name__ == "__main__":
    main()
