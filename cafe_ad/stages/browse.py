"""``cafe-ad browse``: the static site of simulated scenarios under ``reports/browser/``.

Reads the evaluate stage's results tables (``browse.eval_dir``) and its compact histories
(``history.out_dir``, ``cafe_ad/sim/history_store.py``); writes ``index.html`` (every evaluated
run, filterable and sortable), up to ``browse.max_pages`` scenario pages that replay the closed
loop of two planners side by side, the shared ``assets/`` and ``summary.json`` (sizes). Open
``reports/browser/index.html`` in a browser; no server is needed.
"""

from __future__ import annotations

import argparse
import time
from functools import lru_cache
from pathlib import Path

from cafe_ad import outputs
from cafe_ad.browse.build import build_browser
from cafe_ad.browse.config import load_browse_config
from cafe_ad.config import DEFAULT_PARAMS, load_section
from cafe_ad.nuplan.map_io import load_map
from cafe_ad.nuplan.roots import DataConfig, resolve_roots
from cafe_ad.sim.metrics import MetricsConfig
from cafe_ad.sim.results import scored_metric_names_by_observation


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params file")
    p.add_argument("--out-root", type=Path, default=Path("."), help="folder the inputs and outputs live under")


def run(args: argparse.Namespace) -> int:
    start = time.perf_counter()
    cfg = load_browse_config(args.params)
    data_cfg = load_section(DataConfig, "data", args.params)
    roots = resolve_roots(data_cfg)

    @lru_cache(maxsize=None)  # one load per map location, whatever the number of pages
    def maps(name: str):
        return load_map(roots.maps_root, name, data_cfg.maps_version)

    histories = args.out_root / outputs.histories_dir(args.params)
    summary = build_browser(
        args.out_root,
        cfg,
        histories,
        maps,
        scored_metric_names_by_observation(load_section(MetricsConfig, "metrics", args.params)),
    )
    print(
        f"browse: wrote {cfg.out_dir}: {summary.runs} runs in the index, {summary.pages} scenario pages "
        f"({summary.mean_page_bytes / 1e3:.0f} kB each on average, {sum(summary.page_bytes) / 1e6:.2f} MB in all; "
        f"assets {summary.asset_bytes / 1e3:.0f} kB) in {time.perf_counter() - start:.1f} s"
    )
    return 0
