"""``cafe-ad extract``: scenario metadata, the log table, long-tail statistics and their plot.

Logs are read by the configured executor (``executor:``, one task per log); each task returns
one small Arrow table, which the parent appends, in log order, to a Parquet file under a
temporary name (memory stays flat in the number of logs) and renames when every log is done. An
unreadable log is reported on stderr, recorded in the log table's ``error`` column and in the
statistics, and skipped; ``extract.strict`` makes it fatal instead. A task that fails otherwise
(an unexpected exception, a dead worker) after its retries is recorded the same way and in the
failure ledger ``data/scenarios/task_failures.json``; past ``executor.max_failure_share`` the
stage fails.
"""

from __future__ import annotations

import argparse
import os
import sqlite3
import sys
from pathlib import Path
from typing import Optional

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from cafe_ad import outputs
from cafe_ad.config import DEFAULT_PARAMS, load_section
from cafe_ad.execution import ExecutorConfig, TaskFailure, TaskFailuresError, load_executor_config, run_tasks
from cafe_ad.io import atomic_path, write_json, write_parquet
from cafe_ad.nuplan.errors import NuPlanFormatError
from cafe_ad.nuplan.roots import DataConfig, resolve_roots
from cafe_ad.outputs import SCENARIO_TYPE
from cafe_ad.scenarios.config import DescriptorConfig, ExtractConfig
from cafe_ad.scenarios.metadata import (
    LOG_SCHEMA,
    SCENARIO_SCHEMA,
    LogMetadata,
    extract_log,
    failed_log,
    scenario_digest,
)
from cafe_ad.scenarios.plots import long_tail_plot
from cafe_ad.scenarios.stats import count_types, stats_report


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params file")
    p.add_argument("--workers", type=int, default=None, help="override extract.workers (0 = all cores)")
    p.add_argument("--out-root", type=Path, default=Path("."), help="folder the outputs are written under")


def _read_one(context: tuple[DescriptorConfig, str, str], path: Path) -> LogMetadata:
    """Task: one log -> its metadata, or a failed log row naming the reason."""
    cfg, maps_root, maps_version = context
    from cafe_ad.nuplan.log_reader import LogDB
    from cafe_ad.scenarios.route_map import route_map_for

    try:
        with LogDB(path) as db:
            location = db.log.map_version
        return extract_log(path, cfg, route_map_for(maps_root, location, maps_version))
    except (NuPlanFormatError, sqlite3.Error, OSError) as err:
        reason = err.problem if isinstance(err, NuPlanFormatError) else f"{type(err).__name__}: {err}"
        return failed_log(path, reason)


def run_extract(cfg: ExtractConfig, data: DataConfig, out_root: Path, workers: int, executor: ExecutorConfig) -> dict:
    """Run the stage; returns the statistics document. Raises NuPlanFormatError in strict mode and
    TaskFailuresError when more logs failed than ``executor.max_failure_share`` allows."""
    roots = resolve_roots(data)
    n_proc = workers or os.cpu_count() or 1
    files = list(roots.db_files)
    log_rows: list[dict] = []
    types: list[pa.Array] = []
    tokens: list[pa.Array] = []
    with atomic_path(out_root / outputs.SCENARIOS) as tmp, pq.ParquetWriter(tmp, SCENARIO_SCHEMA) as writer:

        def take(i: int, res: Optional[LogMetadata], failure: Optional[TaskFailure]) -> None:
            if failure is not None:
                res = failed_log(files[i], f"{failure.error_type}: {failure.message}")
            if res.log["error"] is not None:
                print(f"extract: skipping {res.log['file']}: {res.log['error']}", file=sys.stderr)
                if cfg.strict:
                    raise NuPlanFormatError(res.log["file"], res.log["error"])
            writer.write_table(res.scenarios)
            log_rows.append(res.log)
            types.append(res.scenarios.column(SCENARIO_TYPE).combine_chunks())
            tokens.append(res.scenarios.column("token").combine_chunks())

        run_tasks(
            _read_one,
            files,
            executor,
            n_proc,
            "extract",
            context=(cfg.descriptors, str(roots.maps_root), data.maps_version),
            keys=[str(f) for f in files],
            ledger=out_root / outputs.SCENARIOS.parent / outputs.TASK_LEDGER_FILE,
            on_result=take,
            unit="log",
        )
    write_parquet(out_root / outputs.LOGS, pa.Table.from_pylist(log_rows, schema=LOG_SCHEMA))

    all_types = pa.concat_arrays(types) if types else pa.array([], pa.string())
    all_tokens = pa.concat_arrays(tokens) if tokens else pa.array([], pa.string())
    tc = count_types(all_types.to_numpy(zero_copy_only=False))
    skipped = [(r["file"], r["error"]) for r in log_rows if r["error"] is not None]
    report = stats_report(
        tc,
        cfg.static_types,
        num_tokens=len(pc.unique(all_tokens)),
        scenarios_digest=scenario_digest(
            all_tokens.to_numpy(zero_copy_only=False), all_types.to_numpy(zero_copy_only=False)
        ),
        logs_read=len(log_rows) - len(skipped),
        skipped=skipped,
    )
    write_json(out_root / outputs.SCENARIO_STATS, report)
    long_tail_plot(tc, out_root / outputs.LONG_TAIL_PLOT)
    return report


def run(args: argparse.Namespace) -> int:
    cfg = load_section(ExtractConfig, "extract", args.params)
    data = load_section(DataConfig, "data", args.params)
    executor = load_executor_config(args.params)
    workers = cfg.workers if args.workers is None else args.workers
    try:
        report = run_extract(cfg, data, args.out_root, workers, executor)
    except (NuPlanFormatError, TaskFailuresError) as err:
        print(f"cafe-ad extract: {err}", file=sys.stderr)
        return 1
    print(
        f"extract: {report['num_scenarios']} scenarios ({report['num_tokens']} tokens, "
        f"{report['num_types']} types) from {report['logs_read']} logs, {report['logs_skipped']} skipped"
    )
    return 0
