"""``cafe-ad analyze``: relevance quantiles, pruning statistics, progress on stationary scenarios
and the long tail vs score, from whatever the upstream stages produced.

Writes ``data/analysis/*.parquet``, ``reports/analysis/*.png`` and ``reports/analysis.json``
(names in ``cafe_ad/analysis/outputs.py``); inputs that a build did not produce are listed in the
json's ``missing`` with the reason.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cafe_ad import outputs
from cafe_ad.analysis.config import AnalyzeConfig
from cafe_ad.analysis.pipeline import AnalyzeInputs, run_analyze
from cafe_ad.config import DEFAULT_PARAMS, load_section
from cafe_ad.features.config import FeatureConfig
from cafe_ad.sim.metrics.config import failed_as_zero


def inputs_from_params(params: Path) -> AnalyzeInputs:
    """The upstream output locations, read from the other stages' sections."""

    cache = load_section(FeatureConfig, "cache", params)
    return AnalyzeInputs(
        train_dir=outputs.train_out_dir(params),
        eval_dir=outputs.EVAL_DIR,
        cache_dir=Path(cache.out_dir),
        scenarios=outputs.SCENARIOS,
        dominant=outputs.DOMINANT_TYPES,
        static_types=outputs.static_types(params),
        current_index=cache.history_steps,
        failed_as_zero=failed_as_zero(params),
        cache_features=cache,
    )


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params file")
    p.add_argument("--out-root", type=Path, default=Path("."), help="folder the inputs and outputs live under")


def run(args: argparse.Namespace) -> int:
    cfg = load_section(AnalyzeConfig, "analyze", args.params)
    doc = run_analyze(cfg, inputs_from_params(args.params), args.out_root)
    print(
        f"analyze: wrote {len(doc['written'])} outputs; {len(doc['missing'])} inputs missing "
        f"(see reports/analysis.json)"
    )
    return 0
