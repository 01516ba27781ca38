"""``cafe-ad mine``: Test14-hard and Test14-random splits on the project's data (cafe_ad/sim/mining.py).

Reads the split stage's table (which tokens are in the pool split) and the extract stage's tags
(every type of a token), simulates the pool with the mining planner, and writes
``data/mine/test14_hard.parquet`` (with the mining planner's score), ``data/mine/test14_random.parquet``,
the stationary set ``data/mine/stationary_moving.parquet`` (static types, expert moves off), the
pool's results ``data/mine/pool_results.parquet`` and ``reports/mine.json``: the sizes, the
candidates per type, and the types short of N (pool) or K (splits), absent types included. The
pool runs on the configured executor; its failure ledger is ``data/mine/task_failures.json``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from cafe_ad import outputs
from cafe_ad.config import DEFAULT_PARAMS, load_section
from cafe_ad.execution import TaskFailuresError
from cafe_ad.io import write_parquet
from cafe_ad.outputs import MINED_COLUMNS, SCENARIO_KEY, SCENARIO_TYPE, MineReport, mined_split_path
from cafe_ad.scenarios.metadata import map_loads
from cafe_ad.sim.evaluation import simulate_table
from cafe_ad.sim.mining import (
    KEY,
    MineConfig,
    candidates,
    hardest,
    random_split,
    sample_pool,
    short_types,
    stationary_split,
    type_counts,
)

MINED = list(MINED_COLUMNS)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=int, default=None, help="simulation processes (default: mine.workers)")
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS)
    p.add_argument("--out-root", type=Path, default=Path("."), help="folder the inputs/outputs live under")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def _read_inputs(root: Path) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """The split table, the extract stage's (token, scenario_type, expert_moves) rows and its
    (log_name, location, map_available) log rows."""
    split_file, tags_file, logs_file = root / outputs.SPLIT, root / outputs.SCENARIOS, root / outputs.LOGS
    for f, stage in ((split_file, "split"), (tags_file, "extract"), (logs_file, "extract")):
        if not f.exists():
            raise FileNotFoundError(f"{f}: not found (run the {stage} stage)")
    split = pd.read_parquet(split_file, columns=[*MINED, "split"])
    tags = pd.read_parquet(tags_file, columns=["token", SCENARIO_TYPE, "expert_moves"])
    logs = pd.read_parquet(logs_file, columns=["log_name", "location", "map_available"])
    return split, tags, logs


def _without_map(split: pd.DataFrame, logs: pd.DataFrame) -> tuple[pd.DataFrame, dict[str, int]]:
    """The split rows whose log's location has a map that loads (extract's ``map_available``),
    and {location: logs left out} for the others: a scenario cannot be simulated without its map,
    so it is neither mined nor put in a split."""
    bad = logs[~map_loads(logs)]
    return split[~split["log_name"].isin(bad["log_name"])], bad.groupby("location").size().astype(int).to_dict()


def mine(root: Path, params: Path, workers: int | None = None, progress: bool = True) -> MineReport:
    """Run the stage under ``root``; returns the report (also written to reports/mine.json)."""
    cfg = load_section(MineConfig, "mine", params)
    static_types = outputs.static_types(params)
    split, tags, logs = _read_inputs(root)
    split, no_map = _without_map(split, logs)
    cands = candidates(split, tags[["token", SCENARIO_TYPE]] if cfg.all_tags else None, cfg)
    pool = sample_pool(cands, cfg)
    scored = simulate_table(
        pool[list(SCENARIO_KEY)],
        cfg.planner,
        cfg.observation,
        "pool",
        cfg.workers if workers is None else workers,
        params,
        progress,
        root,
        ledger=root / outputs.MINE_DIR / outputs.TASK_LEDGER_FILE,
    )
    merged = pool.merge(scored[[*KEY, "score", "status"]], on=KEY, how="left")
    hard = hardest(merged, cfg.keep_per_type)
    rnd = random_split(cands, cfg)
    still = stationary_split(split, tags, static_types, cfg)
    write_parquet(root / outputs.POOL_RESULTS, scored)
    write_parquet(root / mined_split_path("stationary"), still[MINED])
    write_parquet(root / mined_split_path("hard"), hard[[*MINED, "score", "status"]])
    write_parquet(root / mined_split_path("random"), rnd[MINED])
    absent = sorted(t for t, n in type_counts(cands, cfg.types).items() if n == 0)
    report = MineReport(
        planner=cfg.planner,
        observation=cfg.observation,
        pool_split=cfg.pool_split,
        pool_per_type=cfg.pool_per_type,
        keep_per_type=cfg.keep_per_type,
        num_candidates=int(len(cands)),
        num_pool=int(len(pool)),
        num_hard=int(len(hard)),
        num_random=int(len(rnd)),
        num_stationary=int(len(still)),
        logs_without_map=no_map,
        stationary_per_type=type_counts(still, static_types),
        pool_failed=int((scored["status"] != "ok").sum()),
        candidates_per_type=type_counts(cands, cfg.types),
        absent_types=tuple(absent),
        short_types_pool=short_types(pool, cfg.types, cfg.pool_per_type),
        short_types_hard=short_types(hard, cfg.types, cfg.keep_per_type),
        short_types_random=short_types(rnd, cfg.types, cfg.keep_per_type),
        pool_mean_score=float(scored["score"].fillna(0.0).mean()) if len(scored) else None,
        hard_mean_score=float(hard["score"].fillna(0.0).mean()) if len(hard) else None,
    )
    report.write(root)
    return report


def run(args: argparse.Namespace) -> int:
    try:
        report = mine(args.out_root, args.params, args.workers, not args.no_progress)
    except (FileNotFoundError, TaskFailuresError) as err:
        print(f"cafe-ad mine: {err}", file=sys.stderr)
        return 1
    if report.logs_without_map:
        print(
            f"mine: logs left out, their location's map does not load (see the extract stage's messages): "
            f"{report.logs_without_map}",
            file=sys.stderr,
        )
    if report.absent_types:
        print(
            f"mine: {len(report.absent_types)} challenge type(s) absent from the "
            f"{report.pool_split} split: {', '.join(report.absent_types)}",
            file=sys.stderr,
        )
    short = {t: n for t, n in report.short_types_hard.items() if n > 0}
    if short:
        print(f"mine: types with fewer than {report.keep_per_type} scenarios (not padded): {short}", file=sys.stderr)
    print(
        f"mine: {report.num_candidates} candidates, pool {report.num_pool} "
        f"({report.pool_failed} failed), hard {report.num_hard}, random {report.num_random}, "
        f"stationary {report.num_stationary}"
    )
    return 0
