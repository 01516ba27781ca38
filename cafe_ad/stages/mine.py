"""``cafe-ad mine``: Test14-hard and Test14-random splits on the project's data (cafe_ad/sim/mining.py).

Reads the split stage's table, simulates the pool with the mining planner, and writes
``data/mine/test14_hard.parquet`` (with the mining planner's score), ``data/mine/test14_random.parquet``,
the pool's results ``data/mine/pool_results.parquet`` and ``reports/mine.json`` (sizes, short types).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from cafe_ad.config import DEFAULT_PARAMS, load_section
from cafe_ad.io import write_json, write_parquet
from cafe_ad.scenarios import paths
from cafe_ad.sim.mining import MineConfig, hardest, random_split, sample_pool, short_types
from cafe_ad.stages.evaluate import MINE_DIR, simulate_table, split_path

POOL_RESULTS = MINE_DIR / "pool_results.parquet"
REPORT = Path("reports/mine.json")
SPLIT_COLUMNS = ["token", "log_name", "scenario_type"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=int, default=None, help="simulation processes (default: mine.workers)")
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS)
    p.add_argument("--out-root", type=Path, default=Path("."))


def run(args: argparse.Namespace) -> int:
    cfg = load_section(MineConfig, "mine", args.params)
    src = args.out_root / paths.SPLIT
    if not src.exists():
        print(f"cafe-ad mine: {src}: not found (run the split stage)", file=sys.stderr)
        return 1
    table = pd.read_parquet(src, columns=[*SPLIT_COLUMNS, "split"])
    pool = sample_pool(table, cfg)
    workers = cfg.workers if args.workers is None else args.workers
    scored = simulate_table(pool, cfg.planner, cfg.observation, "pool", workers, args.params)
    hard = hardest(pool.merge(scored[["token", "score", "status"]], on="token", how="left"), cfg.keep_per_type)
    rnd = random_split(table, cfg)
    write_parquet(args.out_root / POOL_RESULTS, scored)
    write_parquet(args.out_root / split_path("hard"), hard[[*SPLIT_COLUMNS, "score", "status"]])
    write_parquet(args.out_root / split_path("random"), rnd[SPLIT_COLUMNS])
    report = {
        "planner": cfg.planner, "observation": cfg.observation, "pool_per_type": cfg.pool_per_type,
        "keep_per_type": cfg.keep_per_type, "num_pool": int(len(pool)), "num_hard": int(len(hard)),
        "num_random": int(len(rnd)), "pool_failed": int((scored["status"] != "ok").sum()),
        "short_types_pool": short_types(pool, cfg.types, cfg.pool_per_type),
        "short_types_hard": short_types(hard, cfg.types, cfg.keep_per_type),
        "short_types_random": short_types(rnd, cfg.types, cfg.keep_per_type),
        "hard_mean_score": float(hard["score"].fillna(0.0).mean()) if len(hard) else float("nan"),
    }
    write_json(args.out_root / REPORT, report)
    if report["short_types_hard"]:
        print(f"mine: types with fewer than {cfg.keep_per_type} scenarios: {report['short_types_hard']}", file=sys.stderr)
    print(f"mine: pool {len(pool)}, hard {len(hard)}, random {len(rnd)}")
    return 0
