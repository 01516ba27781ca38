"""``cafe-ad evaluate``: closed-loop simulation + nuPlan scoring of one planner on one split.

Writes ``data/eval/<planner>_<observation>_<split>.parquet`` (one row per scenario, see
``cafe_ad/sim/results.py``) and ``reports/eval/<planner>_<observation>_<split>.json`` (CLS-NR,
CLS-R or, for the observation ``open_loop``, nuPlan's open-loop score OLS: the ego replays the log
and the plans are compared with the expert's future; every metric, every type). The split is a mine-stage output (``hard`` / ``random``).

Planner names (``EVAL_PLANNERS``): the rule-based ``log_replay``, ``idm``, ``pdm_closed``; per
trained variant V (pluto, apt, csfi, cafe) ``V`` = the learned planner without post-processing
and ``V_hybrid`` = with PLUTO's post-processing. Both load ``<train.out_dir>/V/model.pt``; a
missing checkpoint fails the stage before any simulation, naming the file.

A scenario whose planner, simulation or scoring raises is recorded with its traceback (status
'failed') and counted as ``evaluate.failed_scenarios`` says: 'excluded' from the aggregate (the
devkit's, which writes no metrics for a failed simulation) or scored 'zero'; it never stops the run.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Optional

import pandas as pd

from cafe_ad.config import DEFAULT_PARAMS, load_section, read_yaml
from cafe_ad.io import write_json, write_parquet
from cafe_ad.model.variants import VARIANTS
from cafe_ad.nuplan.roots import DataConfig, resolve_roots
from cafe_ad.nuplan.scenario import load_scenario_config
from cafe_ad.sim.config import load_sim_config
from cafe_ad.sim.log_playback import OPEN_LOOP
from cafe_ad.sim.metrics.config import EvaluateConfig, MetricsConfig
from cafe_ad.sim.results import MetricsEvaluator, json_safe, metrics_document, results_table

OBSERVATIONS = ("nonreactive", "reactive", OPEN_LOOP)  # open_loop: the ego replays the log (OLS)
BENCHMARK = {"nonreactive": "CLS-NR", "reactive": "CLS-R", OPEN_LOOP: "OLS"}
MINE_DIR = Path("data/mine")
EVAL_DIR, REPORT_DIR = Path("data/eval"), Path("reports/eval")
# the mine stage's splits -> file stems under MINE_DIR ("stationary": static-type scenarios whose
# expert moves off, for the stationary-progress analysis; not a Test14 split)
SPLIT_FILES = {"hard": "test14_hard", "random": "test14_random", "stationary": "stationary_moving"}
SPLITS = tuple(SPLIT_FILES)
SPLIT_COLUMNS = ["token", "log_name", "scenario_type"]  # what a split file must hold
RULE_BASED = ("log_replay", "idm", "pdm_closed")  # registry names, used as-is
HYBRID_SUFFIX = "_hybrid"
CHECKPOINT_FILE = "model.pt"  # the training stage's final model (cafe_ad.training.checkpoint.MODEL_FILE)


@dataclass(frozen=True)
class EvalPlanner:
    """One evaluate-stage planner.

    Attributes:
        name: the stage's name (output file stem part). kind: the planner registry name
            (``cafe_ad.sim.planners.REGISTRY``). variant: the trained model variant whose
            checkpoint it loads, None for rule-based planners.
    """

    name: str
    kind: str
    variant: Optional[str]


def _planner_table() -> dict[str, EvalPlanner]:
    table = {n: EvalPlanner(n, n, None) for n in RULE_BASED}
    for v in VARIANTS:
        table[v] = EvalPlanner(v, "learned", v)
        table[v + HYBRID_SUFFIX] = EvalPlanner(v + HYBRID_SUFFIX, "hybrid", v)
    return table


EVAL_PLANNERS: dict[str, EvalPlanner] = _planner_table()


class CheckpointMissing(FileNotFoundError):
    """A learned planner's checkpoint is not on disk."""


def split_path(split: str) -> Path:
    """The file of a mined split (any other name: ``<name>.parquet`` beside them)."""
    return MINE_DIR / f"{SPLIT_FILES.get(split, split)}.parquet"


def run_name(planner: str, observation: str, split: str) -> str:
    """The output stem of one run (the report's tables read the same names)."""
    return f"{planner}_{observation}_{split}"


def checkpoint_path(variant: str, params: Path, out_root: Path = Path(".")) -> Path:
    """``<train.out_dir>/<variant>/model.pt`` (a relative out_dir is taken under ``out_root``)."""
    out_dir = Path(read_yaml(params)["train"]["out_dir"])
    return (out_dir if out_dir.is_absolute() else out_root / out_dir) / variant / CHECKPOINT_FILE


def build_planner_factory(name: str, params: Path, out_root: Path = Path(".")):
    """The runner's ``SimScenario -> Planner`` factory of evaluate planner ``name``.

    Raises ValueError for an unknown name and CheckpointMissing when a learned planner's
    checkpoint does not exist.
    """
    from cafe_ad.sim.planners import planner_factory
    from cafe_ad.sim.planners.config import load_planner_config

    if name not in EVAL_PLANNERS:
        raise ValueError(f"unknown planner {name!r}; known: {', '.join(EVAL_PLANNERS)}")
    spec = EVAL_PLANNERS[name]
    pcfg = load_planner_config(params)
    if spec.variant is not None:
        ckpt = checkpoint_path(spec.variant, params, out_root)
        if not ckpt.is_file():
            raise CheckpointMissing(f"planner {name!r}: checkpoint {ckpt} not found "
                                    f"(run `cafe-ad train --variant {spec.variant}` first)")
        pcfg = replace(pcfg, learned=replace(pcfg.learned, checkpoint=str(ckpt)))
    return planner_factory(spec.kind, pcfg, load_sim_config(params))


def simulate_table(table: pd.DataFrame, planner: str, observation: str, split: str, workers: int,
                   params: Path, progress: bool = True, out_root: Path = Path("."),
                   keep_histories: bool = False) -> pd.DataFrame:
    """Simulate and score every (token, log_name, scenario_type) row; the results table
    (``cafe_ad.sim.results.results_table``, one row per input row, failures included).
    ``keep_histories``: also write each compact history (``cafe_ad.sim.history_store``)."""
    from cafe_ad.sim.history_store import HistoryRecorder, load_history_config
    from cafe_ad.sim.runner import ScenarioRef, run_scenarios

    factory = build_planner_factory(planner, params, out_root)
    data_cfg = load_section(DataConfig, "data", params)
    data = resolve_roots(data_cfg)
    dbs = {p.stem: p for p in data.db_files}
    missing = sorted(set(table["log_name"]) - set(dbs))
    if missing:
        raise FileNotFoundError(f"{len(missing)} log(s) of the split are not under {data.data_root}: {missing[:5]}")
    on_history = MetricsEvaluator(load_section(MetricsConfig, "metrics", params),
                                  open_loop=observation == OPEN_LOOP)
    if keep_histories:
        hcfg = load_history_config(params)
        on_history = HistoryRecorder(on_history, out_root / hcfg.out_dir, planner, hcfg)
    refs = [ScenarioRef(dbs[log], tok, typ)
            for tok, log, typ in zip(table["token"], table["log_name"], table["scenario_type"])]
    results = run_scenarios(refs, factory, observation, workers, progress,
                            config=load_sim_config(params), scenario_cfg=load_scenario_config(params),
                            maps_root=data.maps_root, maps_version=data_cfg.maps_version,
                            on_history=on_history,
                            keep_history=False)
    return results_table(results, list(table["log_name"]), planner, observation, split)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--planner", required=True, choices=list(EVAL_PLANNERS))
    p.add_argument("--observation", nargs="+", default=list(OBSERVATIONS), choices=OBSERVATIONS,
                   help="observation model(s) (default: all)")
    p.add_argument("--split", nargs="+", default=list(SPLITS), choices=SPLITS,
                   help="mine-stage split(s) (default: all)")
    p.add_argument("--workers", type=int, default=None, help="simulation processes (default: evaluate.workers)")
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS)
    p.add_argument("--out-root", type=Path, default=Path("."), help="folder the inputs/outputs live under")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def run(args: argparse.Namespace) -> int:
    """Evaluate one planner on each requested observation model x split (one process: the
    imports and the model load are paid once). A scenario in several splits (the mined splits
    overlap, entirely so on a small root) is simulated once per observation model, as the
    outcome depends only on planner, scenario and observation; stops at the first run that
    cannot start."""
    ecfg = load_section(EvaluateConfig, "evaluate", args.params)
    tables = {}
    for split in args.split:
        table = _split_table(args.out_root / split_path(split))
        if table is None:
            return 1
        tables[split] = table
    workers = ecfg.workers if args.workers is None else args.workers
    for observation in args.observation:
        runs = {s: t for s, t in tables.items()
                if s != "stationary" or observation in ecfg.stationary_observations}
        union = pd.concat(list(runs.values()), ignore_index=True).drop_duplicates(SPLIT_COLUMNS, ignore_index=True)
        try:
            full = simulate_table(union, args.planner, observation, "+".join(runs), workers,
                                  args.params, not args.no_progress, args.out_root, keep_histories=True)
        except (CheckpointMissing, FileNotFoundError) as err:
            print(f"cafe-ad evaluate: {err}", file=sys.stderr)
            return 1
        for split, table in runs.items():
            keep = full.merge(table.drop_duplicates(SPLIT_COLUMNS), on=SPLIT_COLUMNS, how="inner")
            _write_run(args, ecfg, keep.assign(split=split)[full.columns].reset_index(drop=True), observation, split)
    return 0


def _split_table(src: Path) -> Optional[pd.DataFrame]:
    """The mined split's (token, log_name, scenario_type) rows, or None (reported) when unusable."""
    if not src.exists():
        print(f"cafe-ad evaluate: {src}: not found (run the mine stage)", file=sys.stderr)
        return None
    table = pd.read_parquet(src)
    absent = [c for c in SPLIT_COLUMNS if c not in table.columns]
    if absent:
        print(f"cafe-ad evaluate: {src}: missing column(s) {absent}", file=sys.stderr)
        return None
    return table[SPLIT_COLUMNS]


def _write_run(args: argparse.Namespace, ecfg: EvaluateConfig, out: pd.DataFrame, observation: str,
               split: str) -> None:
    """Write one (observation, split) run: its results table and its metrics document."""
    name = run_name(args.planner, observation, split)
    write_parquet(args.out_root / EVAL_DIR / f"{name}.parquet", out)
    doc = json_safe(metrics_document(out, load_section(MetricsConfig, "metrics", args.params), ecfg.failed_as_zero))
    doc.update(planner=args.planner, observation=observation, split=split,
               benchmark=BENCHMARK[observation])
    write_json(args.out_root / REPORT_DIR / f"{name}.json", doc)
    for row in out.loc[out["status"] != "ok", ["token", "scenario_type", "traceback"]].itertuples():
        print(f"evaluate: {row.token} ({row.scenario_type}) failed, scored "
              f"{'0' if ecfg.failed_as_zero else 'not counted'}:\n{row.traceback}", file=sys.stderr)
    score = "n/a" if doc["score"] is None else f"{100 * doc['score']:.2f}"
    print(f"evaluate: {name}: {doc['benchmark']} {score} over {doc['num_scenarios']} scenarios "
          f"({doc['num_failed']} failed)")
