"""``cafe-ad evaluate``: closed-loop simulation + nuPlan scoring of one planner on one split.

Writes ``data/eval/<planner>_<observation>_<split>.parquet`` (one row per scenario, see
``cafe_ad/sim/results.py``) and ``reports/eval/<planner>_<observation>_<split>.json`` (CLS-NR or
CLS-R, every metric, every type). The split is a mine-stage output (``hard`` / ``random``).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

import pandas as pd

from cafe_ad.config import DEFAULT_PARAMS, load_section
from cafe_ad.io import write_json, write_parquet
from cafe_ad.nuplan.roots import DataConfig, resolve_roots
from cafe_ad.nuplan.scenario import load_scenario_config
from cafe_ad.sim.config import load_sim_config
from cafe_ad.sim.metrics.config import EvaluateConfig, MetricsConfig
from cafe_ad.sim.results import MetricsEvaluator, metrics_document, results_table

OBSERVATIONS = ("nonreactive", "reactive")
MINE_DIR = Path("data/mine")
EVAL_DIR, REPORT_DIR = Path("data/eval"), Path("reports/eval")
# planner name -> (module, factory builder taking the params path); the planners own the builders
PLANNERS: dict[str, tuple[str, str]] = {
    "log_replay": ("cafe_ad.stages.evaluate", "_log_replay"),
    "idm": ("cafe_ad.sim.planners.idm", "idm_factory"),
    "pdm_closed": ("cafe_ad.sim.planners.pdm", "pdm_closed_factory"),
    "learned": ("cafe_ad.sim.planners.learned", "learned_factory"),
    "hybrid": ("cafe_ad.sim.planners.hybrid", "hybrid_factory"),
}


def _log_replay(params: Path):
    from cafe_ad.sim.planners.log_replay import log_replay_factory

    return log_replay_factory(load_sim_config(params).log_replay)


def planner_factory(name: str, params: Path):
    """The runner's planner factory for ``name`` (ValueError naming the known planners)."""
    if name not in PLANNERS:
        raise ValueError(f"unknown planner {name!r}; known: {', '.join(PLANNERS)}")
    module, attr = PLANNERS[name]
    try:
        builder = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as err:
        raise ValueError(f"planner {name!r}: {module}.{attr} is not available ({err})") from None
    return builder(params)


def split_path(split: str) -> Path:
    return MINE_DIR / f"test14_{split}.parquet"


def simulate_table(table: pd.DataFrame, planner: str, observation: str, split: str, workers: int,
                   params: Path, progress: bool = True) -> pd.DataFrame:
    """Simulate and score every (token, log_name, scenario_type) row; the results table."""
    from cafe_ad.sim.runner import ScenarioRef, run_scenarios

    data = resolve_roots(load_section(DataConfig, "data", params))
    dbs = {p.stem: p for p in data.db_files}
    missing = sorted(set(table["log_name"]) - set(dbs))
    if missing:
        raise FileNotFoundError(f"{len(missing)} logs of the split are not under {data.data_root}: {missing[:5]}")
    refs = [ScenarioRef(dbs[l], t, s) for t, l, s in zip(table["token"], table["log_name"], table["scenario_type"])]
    cfg = load_section(MetricsConfig, "metrics", params)
    results = run_scenarios(refs, planner_factory(planner, params), observation, workers, progress,
                            config=load_sim_config(params), scenario_cfg=load_scenario_config(params),
                            maps_root=data.maps_root, maps_version=load_section(DataConfig, "data", params).maps_version,
                            on_history=MetricsEvaluator(cfg), keep_history=False)
    return results_table(results, list(table["log_name"]), planner, observation, split)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--planner", required=True, choices=sorted(PLANNERS))
    p.add_argument("--observation", required=True, choices=OBSERVATIONS)
    p.add_argument("--split", required=True, help="a mine-stage split: hard or random")
    p.add_argument("--workers", type=int, default=None, help="simulation processes (default: evaluate.workers)")
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS)
    p.add_argument("--out-root", type=Path, default=Path("."))


def run(args: argparse.Namespace) -> int:
    ecfg = load_section(EvaluateConfig, "evaluate", args.params)
    src = args.out_root / split_path(args.split)
    if not src.exists():
        print(f"cafe-ad evaluate: {src}: not found (run the mine stage)", file=sys.stderr)
        return 1
    table = pd.read_parquet(src, columns=["token", "log_name", "scenario_type"])
    workers = ecfg.workers if args.workers is None else args.workers
    out = simulate_table(table, args.planner, args.observation, args.split, workers, args.params)
    name = f"{args.planner}_{args.observation}_{args.split}"
    write_parquet(args.out_root / EVAL_DIR / f"{name}.parquet", out)
    doc = metrics_document(out, load_section(MetricsConfig, "metrics", args.params), ecfg.failed_as_zero)
    doc.update(planner=args.planner, observation=args.observation, split=args.split,
               benchmark="CLS-NR" if args.observation == "nonreactive" else "CLS-R")
    write_json(args.out_root / REPORT_DIR / f"{name}.json", doc)
    for tb in out.loc[out["status"] != "ok", ["token", "traceback"]].itertuples():
        print(f"evaluate: {tb.token} failed:\n{tb.traceback}", file=sys.stderr)
    print(f"evaluate: {name}: {doc['benchmark']} {100 * doc['score']:.2f} over {doc['num_scenarios']} scenarios "
          f"({doc['num_failed']} failed)")
    return 0
