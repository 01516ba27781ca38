"""``cafe-ad synth``: write the synthetic nuPlan-format root (maps + log DBs), resuming.

With a real nuPlan root configured (``data.nuplan_root`` or NUPLAN_DATA_ROOT) nothing is
generated: the synthetic root only gets a small SOURCE.json naming the real root, so the DVC
graph stays the same.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from cafe_ad.config import DEFAULT_PARAMS, from_mapping, read_yaml
from cafe_ad.execution import TaskFailuresError, load_executor_config
from cafe_ad.io import prepare_resumable_dir, source_digest, write_json
from cafe_ad.nuplan.roots import DataConfig, real_root
from cafe_ad.outputs import TASK_LEDGER_FILE
from cafe_ad.synth.config import synth_config_from_mapping

# Every module whose code shapes a log's contents (tests/test_fingerprints.py checks it against
# the synth package's imports): a finished log is reused on a rerun only if none of them changed.
SYNTH_CODE = ("cafe_ad.synth", "cafe_ad.nuplan", "cafe_ad.idm", "cafe_ad.geometry", "cafe_ad.constants")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params file")
    p.add_argument("--out", type=Path, default=None, help="output root (default: data.synthetic_root)")
    p.add_argument("--logs", type=int, default=None, help="number of logs (default: synth.logs)")
    p.add_argument("--seed", type=int, default=None, help="root seed (default: synth.seed)")
    p.add_argument("--workers", type=int, default=None, help="parallel processes (default: synth.workers)")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def run(args: argparse.Namespace) -> int:
    from cafe_ad.synth.generator import generate

    params = read_yaml(args.params)
    data = from_mapping(DataConfig, params["data"], source=str(args.params), prefix="data.")
    cfg = synth_config_from_mapping(params["synth"], source=str(args.params))
    overrides = {
        k: v for k, v in (("logs", args.logs), ("seed", args.seed), ("workers", args.workers)) if v is not None
    }
    cfg = dataclasses.replace(cfg, **overrides)
    cfg.validate()
    out = Path(args.out) if args.out is not None else Path(data.synthetic_root)
    real = real_root(data)
    # Finished logs are reused on a rerun only if the same params and code made them.
    fingerprint = (
        {"real": str(real)}
        if real is not None
        else {
            "synth": dataclasses.asdict(dataclasses.replace(cfg, workers=0)),
            "code": source_digest(*SYNTH_CODE),
        }
    )
    prepare_resumable_dir(out, fingerprint)
    if real is not None:
        write_json(out / "SOURCE.json", {"source": "real", "nuplan_root": str(real)})
        print(f"synth: real nuPlan root configured ({real}); wrote only {out / 'SOURCE.json'}")
        return 0
    try:
        summary = generate(
            out, cfg, workers=cfg.workers, progress=not args.no_progress, executor=load_executor_config(args.params)
        )
    except TaskFailuresError as err:
        print(f"cafe-ad synth: {err}", file=sys.stderr)
        return 1
    if summary["failed"]:  # below the failure share: the rest is written, the root is not complete
        print(
            f"synth: {len(summary['failed'])} log(s) failed, see {out / TASK_LEDGER_FILE}; rerun to write them",
            file=sys.stderr,
        )
        return 1
    write_json(out / "SOURCE.json", {"source": "synthetic", "seed": cfg.seed, "logs": cfg.logs})
    print(json.dumps({k: v for k, v in summary.items() if k != "tag_histogram"}))
    hist = summary["tag_histogram"]
    total = sum(hist.values()) or 1
    for name, n in sorted(hist.items(), key=lambda kv: -kv[1]):
        print(f"  {name:60s} {n:7d} {100.0 * n / total:5.1f}%")
    return 0
