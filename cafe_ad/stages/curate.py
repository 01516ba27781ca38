"""``cafe-ad curate --strategy NAME``: one curated training split (cafe_ad/curation).

Reads the extract stage's metadata (every tag row, with the descriptors ``dedup`` compares) and
the split stage's table and report (its test/val logs: whole logs, so the training candidates
are every filtered scenario of the other logs), runs the strategy and writes
``<curate.out_dir>/<strategy>/``. ``hard`` first scores a seeded pool of candidates with its
proxy (``cafe_ad/curation/proxy.py``). One DVC matrix item per strategy, so ``dvc repro``
redoes only the strategies whose inputs changed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from cafe_ad import outputs
from cafe_ad.config import DEFAULT_PARAMS, load_section
from cafe_ad.curation.config import STRATEGIES, CurateConfig
from cafe_ad.curation.curate import proxy_pool, train_pool
from cafe_ad.curation.export import Curated, build, write
from cafe_ad.curation.proxy import proxy_scores
from cafe_ad.scenarios.config import SplitConfig
from cafe_ad.scenarios.metadata import map_loads


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--strategy", required=True, choices=STRATEGIES, help="the strategy to write")
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params file")
    p.add_argument("--out-root", type=Path, default=Path("."), help="folder the inputs/outputs live under")


def curate(strategy: str, root: Path, params: Path) -> Curated:
    """Run one strategy under ``root`` and write its folder; returns what was written."""
    cfg = load_section(CurateConfig, "curate", params)
    if strategy not in cfg.strategies:
        raise ValueError(f"{params}: strategy {strategy!r} is not in curate.strategies {list(cfg.strategies)}")
    split_cfg = load_section(SplitConfig, "split", params)
    static_types = outputs.static_types(params)
    needed = ((outputs.SCENARIOS, "extract"), (outputs.SPLIT, "split"), (outputs.SPLIT_REPORT, "split"))
    for rel, stage in needed:
        if not (root / rel).exists():
            raise FileNotFoundError(f"{root / rel}: not found (run the {stage} stage)")
    metadata = pd.read_parquet(root / outputs.SCENARIOS)
    split_table = pd.read_parquet(root / outputs.SPLIT)
    report = outputs.SplitReport.read(root)
    held = [*report.test_logs, *report.val_logs]
    pool = train_pool(metadata, split_cfg, held)
    size = cfg.size if cfg.size is not None else split_cfg.train_size
    score = cost = None
    if strategy == "hard":
        logs_file = root / outputs.LOGS
        if not logs_file.exists():
            raise FileNotFoundError(f"{logs_file}: not found (run the extract stage)")
        logs = pd.read_parquet(logs_file, columns=["log_name", "map_available"])
        with_map = logs.loc[map_loads(logs), "log_name"].tolist()
        score, cost = proxy_scores(pool, proxy_pool(pool, cfg), cfg.hard, params, root, with_map)
    tags = metadata[[outputs.TOKEN, outputs.SCENARIO_TYPE]]
    curated = build(strategy, split_table, pool, size, cfg, tags, static_types, score, cost)
    write(root / outputs.curate_dir(params) / strategy, curated)
    return curated


def run(args: argparse.Namespace) -> int:
    try:
        curated = curate(args.strategy, args.out_root, args.params)
    except (FileNotFoundError, ValueError) as err:
        print(f"cafe-ad curate: {err}", file=sys.stderr)
        return 1
    m = curated.manifest
    line = (
        f"curate {m.strategy}: {m.size} training scenarios of {m.candidates} candidates, "
        f"{len(m.counts)} types, {len(m.dominant_types)} dominant, static share {m.static_share:.2f}, "
        f"{m.seconds:.2f} s"
    )
    if m.proxy is not None:
        line += f"; proxy {m.proxy.scored} scored ({m.proxy.hard} hard) in {m.proxy.cpu_s:.1f} CPU s"
    print(line)
    return 0
