"""Replay the expert on the scenarios of an evaluate table over another root (e.g. new maps).

    .venv/bin/python benchmarks/log_replay_rescore.py --root ROOT --table data/eval/log_replay_nonreactive_hard.parquet

Takes the (log, token, type) rows of an evaluate-stage table and runs log replay, non-reactive,
with the same metrics on ``--root``, whose logs must carry the same names (a root with the old
logs and regenerated maps shows what a map change alone does to the expert's score). Prints the
CLS, the multiplier means and per scenario the table's old score beside the new one.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench_evaluate import PARAMS  # noqa: E402

from cafe_ad.config import load_section  # noqa: E402
from cafe_ad.nuplan.roots import DataConfig, resolve_roots  # noqa: E402
from cafe_ad.nuplan.scenario import load_scenario_config  # noqa: E402
from cafe_ad.sim.config import load_sim_config  # noqa: E402
from cafe_ad.sim.evaluation import build_planner_factory  # noqa: E402
from cafe_ad.sim.metrics.config import MetricsConfig  # noqa: E402
from cafe_ad.sim.results import MetricsEvaluator  # noqa: E402
from cafe_ad.sim.runner import ScenarioRef, run_scenarios  # noqa: E402

MULTIPLIERS = ("drivable_area_compliance", "no_ego_at_fault_collisions", "time_to_collision_within_bound")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, required=True)
    ap.add_argument("--table", type=Path, required=True)
    args = ap.parse_args()
    data = load_section(DataConfig, "data", PARAMS)
    roots = resolve_roots(dataclasses.replace(data, nuplan_root=None, synthetic_root=str(args.root)), env={})
    dbs = {d.stem: d for d in roots.db_files}
    table = pd.read_parquet(args.table)
    missing = sorted(set(table["log_name"]) - set(dbs))
    if missing:
        raise SystemExit(f"{args.root}: no log DB for {missing} (from {args.table})")
    refs = [ScenarioRef(dbs[r.log_name], r.token, r.scenario_type) for r in table.itertuples()]
    res = run_scenarios(
        refs,
        build_planner_factory("log_replay", PARAMS),
        "nonreactive",
        1,
        False,
        config=load_sim_config(PARAMS),
        scenario_cfg=load_scenario_config(PARAMS),
        maps_root=roots.maps_root,
        maps_version=data.maps_version,
        on_history=MetricsEvaluator(load_section(MetricsConfig, "metrics", PARAMS)),
        keep_history=False,
    )
    out = pd.DataFrame([r.output for r in res])
    means = ", ".join(f"{m} {out[m].mean():.2f}" for m in MULTIPLIERS)
    print(
        f"log replay, nonreactive: CLS {100 * out['score'].mean():.2f} over {len(out)} scenarios ({means}); "
        f"the table's: {100 * table['score'].mean():.2f}"
    )
    print(
        pd.DataFrame(
            {
                "token": table["token"],
                "type": table["scenario_type"],
                "old": table["score"].round(3),
                "new": out["score"].round(3),
                **{m: out[m] for m in MULTIPLIERS},
            }
        ).to_string(index=False)
    )


if __name__ == "__main__":
    main()
