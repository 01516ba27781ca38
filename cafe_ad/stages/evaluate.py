"""``cafe-ad evaluate``: closed-loop simulation + nuPlan scoring of one planner on one split.

Writes ``data/eval/<planner>_<observation>_<split>.parquet`` (one row per scenario, see
``cafe_ad/sim/results.py``) and ``reports/eval/<planner>_<observation>_<split>.json`` (CLS-NR,
CLS-R or, for the observation ``open_loop``, nuPlan's open-loop score OLS: the ego replays the log
and the plans are compared with the expert's future; every metric, every type). The split is a mine-stage output (``hard`` / ``random``).

Planner names: ``cafe_ad.sim.evaluation.EVAL_PLANNERS`` (rule-based, learned, hybrid); output
names: ``cafe_ad.outputs``.

A scenario whose planner, simulation or scoring raises is recorded with its traceback (status
'failed') and counted as ``evaluate.failed_scenarios`` says: 'excluded' from the aggregate (the
devkit's, which writes no metrics for a failed simulation) or scored 'zero'; it never stops the run.
The scenarios run on the configured executor (``executor:``); a task whose worker died is retried,
then recorded as failed the same way and in ``data/eval/<planner>_<observation>_task_failures.json``,
and past ``executor.max_failure_share`` the stage fails.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from cafe_ad import outputs
from cafe_ad.config import DEFAULT_PARAMS, load_section
from cafe_ad.curation.runs import TRAIN_DIR, eval_root, load_runs_config, runs_root
from cafe_ad.execution import TaskFailuresError
from cafe_ad.io import write_json, write_parquet
from cafe_ad.outputs import MINED_SPLITS, OBSERVATIONS, SCENARIO_KEY, SCENARIO_TYPE, STATIONARY
from cafe_ad.sim.evaluation import (
    BENCHMARK,
    EVAL_PLANNERS,
    CheckpointMissing,
    read_scenario_table,
    simulate_table,
)
from cafe_ad.sim.metrics.config import EvaluateConfig, MetricsConfig
from cafe_ad.sim.results import json_safe, metrics_document

KEY = list(SCENARIO_KEY)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--planner", required=True, choices=list(EVAL_PLANNERS))
    p.add_argument(
        "--observation",
        nargs="+",
        default=None,
        choices=OBSERVATIONS,
        help="observation model(s) (default: the planner's, evaluate.planner_observations)",
    )
    p.add_argument(
        "--split",
        nargs="+",
        default=None,
        choices=MINED_SPLITS,
        help="mine-stage split(s) (default: the planner's, evaluate.planner_splits)",
    )
    p.add_argument("--workers", type=int, default=None, help="simulation processes (default: evaluate.workers)")
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS)
    p.add_argument("--out-root", type=Path, default=Path("."), help="folder the inputs/outputs live under")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.add_argument(
        "--curated",
        default=None,
        metavar="STRATEGY",
        help="evaluate the model trained on this strategy's curated split (train --curated); the "
        "outputs go under <curate.runs.root>/<strategy>/eval/<planner>/",
    )


def run(args: argparse.Namespace) -> int:
    """Evaluate one planner on each requested observation model x split (one process: the
    imports and the model load are paid once). A scenario in several splits (the mined splits
    overlap, entirely so on a small root) is simulated once per observation model, as the
    outcome depends only on planner, scenario and observation; stops at the first run that
    cannot start."""
    ecfg = load_section(EvaluateConfig, "evaluate", args.params)
    planned = outputs.eval_runs(ecfg, args.planner)
    if args.curated is not None:  # a curated planner runs what curate.runs lists
        runs_cfg = load_runs_config(args.params)
        args.split = args.split or list(runs_cfg.splits)
        args.observation = args.observation or list(runs_cfg.observations)
    splits = args.split or [s for s in MINED_SPLITS if any(s == r[1] for r in planned)]
    observations = args.observation or [o for o in OBSERVATIONS if any(o == r[0] for r in planned)]
    tables = {}
    for split in splits:
        try:
            tables[split] = read_scenario_table(args.out_root / outputs.mined_split_path(split))
        except (FileNotFoundError, ValueError) as err:
            print(f"cafe-ad evaluate: {err}", file=sys.stderr)
            return 1
    workers = ecfg.workers if args.workers is None else args.workers
    dest, model_dir = args.out_root, None
    if args.curated is not None:
        try:
            dest = args.out_root / eval_root(args.curated, args.planner, args.params)
            model_dir = args.out_root / runs_root(args.curated, args.params) / TRAIN_DIR
        except ValueError as err:
            print(f"cafe-ad evaluate: {err}", file=sys.stderr)
            return 1
    for observation in observations:
        runs = {
            s: t
            for s, t in tables.items()
            if (s != STATIONARY or observation in ecfg.stationary_observations)
            and (args.split is not None or (observation, s) in planned)
        }
        if not runs:
            continue
        union = pd.concat(list(runs.values()), ignore_index=True).drop_duplicates(KEY, ignore_index=True)
        try:
            full = simulate_table(
                union,
                args.planner,
                observation,
                "+".join(runs),
                workers,
                args.params,
                not args.no_progress,
                dest,
                keep_histories=True,
                ledger=dest / outputs.EVAL_DIR / f"{args.planner}_{observation}_{outputs.TASK_LEDGER_FILE}",
                model_dir=model_dir,
            )
        except (CheckpointMissing, FileNotFoundError, TaskFailuresError) as err:
            print(f"cafe-ad evaluate: {err}", file=sys.stderr)
            return 1
        for split, table in runs.items():
            keep = full.merge(table.drop_duplicates(KEY), on=KEY, how="inner")
            out = keep.assign(split=split)[full.columns].reset_index(drop=True)
            _write_run(args, ecfg, dest, out, observation, split)
    return 0


def _write_run(
    args: argparse.Namespace, ecfg: EvaluateConfig, dest: Path, out: pd.DataFrame, observation: str, split: str
) -> None:
    """Write one (observation, split) run under ``dest``: its results table and its metrics document."""
    name = outputs.run_name(args.planner, observation, split)
    write_parquet(dest / outputs.eval_table_path(args.planner, observation, split), out)
    doc = json_safe(metrics_document(out, load_section(MetricsConfig, "metrics", args.params), ecfg.failed_as_zero))
    doc.update(planner=args.planner, observation=observation, split=split, benchmark=BENCHMARK[observation])
    write_json(dest / outputs.eval_report_path(args.planner, observation, split), doc)
    for row in out.loc[out["status"] != "ok", ["token", SCENARIO_TYPE, "traceback"]].itertuples():
        print(
            f"evaluate: {row.token} ({row.scenario_type}) failed, scored "
            f"{'0' if ecfg.failed_as_zero else 'not counted'}:\n{row.traceback}",
            file=sys.stderr,
        )
    score = "n/a" if doc["score"] is None else f"{100 * doc['score']:.2f}"
    print(
        f"evaluate: {name}: {doc['benchmark']} {score} over {doc['num_scenarios']} scenarios "
        f"({doc['num_failed']} failed)"
    )
