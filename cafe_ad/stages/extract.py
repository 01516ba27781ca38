"""``cafe-ad extract``: scenario metadata, the log table, long-tail statistics and their plot.

Logs are read in parallel (one task per log); each worker returns one small Arrow table, which
the parent appends to a Parquet file under a temporary name (memory stays flat in the number of
logs) and renames when every log is done. An unreadable log is reported on stderr, recorded in
the log table's ``error`` column and in the statistics, and skipped; ``extract.strict`` makes it
fatal instead.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sqlite3
import sys
from functools import partial
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
from tqdm import tqdm

from cafe_ad.config import DEFAULT_PARAMS, load_section
from cafe_ad.io import atomic_path, write_json, write_parquet
from cafe_ad.nuplan.errors import NuPlanFormatError
from cafe_ad.nuplan.roots import DataConfig, resolve_roots
from cafe_ad.scenarios import paths
from cafe_ad.scenarios.config import DescriptorConfig, ExtractConfig
from cafe_ad.scenarios.metadata import LOG_SCHEMA, SCENARIO_SCHEMA, LogMetadata, extract_log, failed_log
from cafe_ad.scenarios.plots import long_tail_plot
from cafe_ad.scenarios.stats import count_types, stats_report


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params file")
    p.add_argument("--workers", type=int, default=None, help="override extract.workers (0 = all cores)")
    p.add_argument("--out-root", type=Path, default=Path("."), help="folder the outputs are written under")


def _read_one(path: Path, cfg: DescriptorConfig, maps_root: str, maps_version: str) -> LogMetadata:
    """Worker: one log -> its metadata, or a failed log row naming the reason."""
    from cafe_ad.nuplan.log_reader import LogDB
    from cafe_ad.scenarios.route_map import route_map_for

    try:
        with LogDB(path) as db:
            location = db.log.map_version
        return extract_log(path, cfg, route_map_for(maps_root, location, maps_version))
    except (NuPlanFormatError, sqlite3.Error, OSError) as err:
        reason = err.problem if isinstance(err, NuPlanFormatError) else f"{type(err).__name__}: {err}"
        return failed_log(path, reason)


def run_extract(cfg: ExtractConfig, data: DataConfig, out_root: Path, workers: int) -> dict:
    """Run the stage; returns the statistics document. Raises NuPlanFormatError in strict mode."""
    roots = resolve_roots(data)
    n_proc = workers or os.cpu_count() or 1
    task = partial(_read_one, cfg=cfg.descriptors, maps_root=str(roots.maps_root),
                   maps_version=data.maps_version)
    log_rows: list[dict] = []
    types: list[pa.Array] = []
    tokens: list[pa.Array] = []
    with atomic_path(out_root / paths.SCENARIOS) as tmp, pq.ParquetWriter(tmp, SCENARIO_SCHEMA) as writer:
        ctx = multiprocessing.get_context("fork" if sys.platform.startswith("linux") else "spawn")
        pool = ctx.Pool(min(n_proc, len(roots.db_files))) if n_proc > 1 else None
        try:
            results = pool.imap(task, roots.db_files) if pool else map(task, roots.db_files)
            for res in tqdm(results, total=len(roots.db_files), desc="extract", unit="log", file=sys.stderr):
                if res.log["error"] is not None:
                    print(f"extract: skipping {res.log['file']}: {res.log['error']}", file=sys.stderr)
                    if cfg.strict:
                        raise NuPlanFormatError(res.log["file"], res.log["error"])
                writer.write_table(res.scenarios)
                log_rows.append(res.log)
                types.append(res.scenarios.column("scenario_type").combine_chunks())
                tokens.append(res.scenarios.column("token").combine_chunks())
        finally:
            if pool:
                pool.terminate()
    write_parquet(out_root / paths.LOGS, pa.Table.from_pylist(log_rows, schema=LOG_SCHEMA))

    all_types = pa.concat_arrays(types) if types else pa.array([], pa.string())
    all_tokens = pa.concat_arrays(tokens) if tokens else pa.array([], pa.string())
    tc = count_types(all_types.to_numpy(zero_copy_only=False))
    skipped = [(r["file"], r["error"]) for r in log_rows if r["error"] is not None]
    report = stats_report(tc, cfg.static_types, num_tokens=len(pc.unique(all_tokens)),
                          logs_read=len(log_rows) - len(skipped), skipped=skipped)
    write_json(out_root / paths.SCENARIO_STATS, report)
    long_tail_plot(tc, out_root / paths.LONG_TAIL_PLOT)
    return report


def run(args: argparse.Namespace) -> int:
    cfg = load_section(ExtractConfig, "extract", args.params)
    data = load_section(DataConfig, "data", args.params)
    workers = cfg.workers if args.workers is None else args.workers
    try:
        report = run_extract(cfg, data, args.out_root, workers)
    except NuPlanFormatError as err:
        print(f"cafe-ad extract: {err}", file=sys.stderr)
        return 1
    print(f"extract: {report['num_scenarios']} scenarios ({report['num_tokens']} tokens, "
          f"{report['num_types']} types) from {report['logs_read']} logs, {report['logs_skipped']} skipped")
    return 0
