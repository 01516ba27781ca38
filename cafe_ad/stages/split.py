"""``cafe-ad split``: train/val/test split table, type ids and the dominant-type mask.

Reads the extract stage's scenario metadata; the rules are in ``cafe_ad/scenarios/split.py``.
Unknown tokens of ``split.token_list`` are counted and the first few named in reports/split.json
(and on stderr).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pyarrow.parquet as pq

from cafe_ad import outputs
from cafe_ad.config import DEFAULT_PARAMS, load_section
from cafe_ad.io import write_json, write_parquet
from cafe_ad.nuplan.errors import NuPlanFormatError
from cafe_ad.outputs import SCENARIO_TYPE
from cafe_ad.scenarios.config import SplitConfig
from cafe_ad.scenarios.split import make_split
from cafe_ad.scenarios.token_files import read_token_list

INPUT_COLUMNS = ["token", "log_name", "map_name", "timestamp_us", SCENARIO_TYPE]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params file")
    p.add_argument("--out-root", type=Path, default=Path("."), help="folder the inputs/outputs live under")


def run(args: argparse.Namespace) -> int:
    cfg = load_section(SplitConfig, "split", args.params)
    src = args.out_root / outputs.SCENARIOS
    if not src.exists():
        print(f"cafe-ad split: {src}: not found (run the extract stage)", file=sys.stderr)
        return 1
    try:
        tokens = read_token_list(cfg.token_list) if cfg.token_list else None
    except (NuPlanFormatError, OSError) as err:
        print(f"cafe-ad split: {err}", file=sys.stderr)
        return 1
    metadata = pq.read_table(src, columns=INPUT_COLUMNS).to_pandas()
    res = make_split(metadata, cfg, tokens)
    write_parquet(args.out_root / outputs.SPLIT, res.table)
    write_json(args.out_root / outputs.SCENARIO_TYPES, res.type_ids)
    write_json(args.out_root / outputs.DOMINANT_TYPES, res.dominant)
    res.report.write(args.out_root)
    check = res.report.token_list
    if check and check.unknown:
        print(
            f"split: {check.unknown} of {check.listed} listed tokens are not in the metadata, "
            f"e.g. {', '.join(check.first_unknown)}",
            file=sys.stderr,
        )
    print(
        f"split: train {res.report.num_train}, val {res.report.num_val}, test {res.report.num_test}; "
        f"{len(res.type_ids)} types, {len(res.dominant['dominant_types'])} dominant"
    )
    return 0
