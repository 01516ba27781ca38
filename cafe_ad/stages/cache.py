"""``cafe-ad cache [--workers N]``: build the feature cache (Parquet shards + index + summary).

Work unit: one log. Its split rows (sorted by time, then token) are cut into shards of
``cache.shard_size``; shard k of a log is ``shards/<log_name>-<k:04d>.parquet`` and holds the
samples of rows [k * shard_size, (k + 1) * shard_size) that built (failures are recorded in the
shard's metadata). A shard is complete iff its final name exists, so a rerun builds only the
missing shards. At the end ``index.parquet`` (one row per sample) and ``summary.json`` (DVC
metrics: counts, failures by reason, bytes per sample) are rewritten from the shards.

The jobs run on the configured executor (``executor:``): a task writes its shards and returns
only counts. A job that fails after its retries (an exception outside the per-sample handling,
a dead worker) leaves its shards missing, so a rerun builds them; it is written to the failure
ledger ``<cache dir>/task_failures.json``, and past ``executor.max_failure_share`` the stage fails.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import logging
import sys
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from cafe_ad.config import DEFAULT_PARAMS, load_section
from cafe_ad.execution import ExecutorConfig, TaskFailuresError, load_executor_config, run_tasks
from cafe_ad.features.builder import MapContext, build_log_samples, requests_by_log
from cafe_ad.features.config import FeatureConfig
from cafe_ad.features.map_features import MapPolylines
from cafe_ad.features.store import INDEX_FILE, FeatureStore, SampleFailure, write_shard
from cafe_ad.io import atomic_path, prepare_resumable_dir, source_digest
from cafe_ad.nuplan.map_io import load_map
from cafe_ad.nuplan.roots import DataConfig, resolve_roots
from cafe_ad.outputs import CACHE_FAILURES_FILE, TASK_LEDGER_FILE, CacheSummary

log = logging.getLogger(__name__)

REASON_CHARS = 80  # failures are grouped in the summary by the first characters of the reason


@dataclass(frozen=True)
class ShardJob:
    """One log's missing shards: which rows of its requests go to which shard path."""

    log_name: str
    db_path: Optional[Path]
    requests: pd.DataFrame
    shards: tuple[tuple[int, Path], ...]  # (k, path): rows [k * size, (k + 1) * size)


# Every module whose code shapes a shard's features (tests/test_fingerprints.py checks it against
# the features package's imports): a finished shard is reused on a rerun only if none changed.
CACHE_CODE = ("cafe_ad.features", "cafe_ad.nuplan", "cafe_ad.geometry", "cafe_ad.constants")


def shard_path(store: FeatureStore, log_name: str, k: int) -> Path:
    return store.shards_dir / f"{log_name}-{k:04d}.parquet"


def plan_jobs(
    table: pd.DataFrame, db_files: dict[str, Path], store: FeatureStore, cfg: FeatureConfig
) -> list[ShardJob]:
    """The logs that still have missing shards (complete shards are skipped)."""
    jobs = []
    for log_name, rows in requests_by_log(table).items():
        n_shards = -(-len(rows) // cfg.shard_size)
        missing = tuple((k, p) for k in range(n_shards) if not (p := shard_path(store, log_name, k)).exists())
        if missing:
            jobs.append(ShardJob(log_name, db_files.get(log_name), rows, missing))
    return jobs


_MAPS: dict[tuple[str, str, str], MapContext] = {}  # per worker process


def _map_provider(maps_root: Path, version: str, points_per_side: int):
    def get(location: str) -> MapContext:
        key = (str(maps_root), location, version)
        if key not in _MAPS:
            api = load_map(maps_root, location, version)
            _MAPS[key] = MapContext(api, MapPolylines.from_map(api, points_per_side))
        return _MAPS[key]

    return get


def run_job(context: tuple[Path, str, FeatureConfig], job: ShardJob) -> tuple[str, int, int]:
    """Task: build and write one log's missing shards; returns (log, built, failed)."""
    maps_root, maps_version, cfg = context
    built = failed = 0
    maps = _map_provider(maps_root, maps_version, cfg.points_per_side)
    for k, path in job.shards:
        rows = job.requests.iloc[k * cfg.shard_size : (k + 1) * cfg.shard_size]
        if job.db_path is None:
            samples, failures = (
                [],
                [SampleFailure(str(t), f"log {job.log_name} not found under the data root") for t in rows["token"]],
            )
        else:
            samples, failures = build_log_samples(job.db_path, rows, maps, cfg)
        for f in failures:
            log.warning("cache: skipped sample %s of %s: %s", f.token, job.log_name, f.reason)
        write_shard(path, samples, failures, cfg.row_group_size)
        built, failed = built + len(samples), failed + len(failures)
    return job.log_name, built, failed


def write_summary(store: FeatureStore, requested: int) -> CacheSummary:
    """Rewrite index.parquet, failures.parquet and summary.json from the shards."""
    store.write_index()
    meta = pq.read_table(store.root / INDEX_FILE, columns=["split"]).to_pandas()
    failures = store.failures()
    with atomic_path(store.root / CACHE_FAILURES_FILE) as tmp:
        pq.write_table(
            pa.table(
                {"token": [f.token for f in failures], "reason": [f.reason for f in failures]},
                schema=pa.schema([("token", pa.string()), ("reason", pa.string())]),
            ),
            tmp,
        )
    shard_bytes = sum(p.stat().st_size for p in store.shard_paths())
    built = len(meta)
    summary = CacheSummary(
        samples_requested=requested,
        samples_built=built,
        samples_failed=len(failures),
        failures_by_reason=dict(sorted(Counter(f.reason[:REASON_CHARS] for f in failures).items())),
        samples_by_split={str(k): int(v) for k, v in sorted(meta["split"].value_counts().items())},
        shards=len(store.shard_paths()),
        shard_bytes=shard_bytes,
        bytes_per_sample=shard_bytes / built if built else 0.0,
    )
    summary.write(store.root)
    return summary


def build_cache(cfg: FeatureConfig, data: DataConfig, workers: int, executor: ExecutorConfig) -> CacheSummary:
    """The whole stage: plan, build the missing shards in parallel, summarise. Raises
    TaskFailuresError when more jobs failed than ``executor.max_failure_share`` allows."""
    roots = resolve_roots(data)
    store = FeatureStore(Path(cfg.out_dir))
    # Shards are reused on a rerun only if they were built from the same config and split.
    fingerprint = {
        "cache": {k: v for k, v in dataclasses.asdict(cfg).items() if k != "workers"},
        "split_md5": hashlib.md5(Path(cfg.split_path).read_bytes()).hexdigest(),
        "logs": sorted(p.name for p in roots.db_files),
        "code": source_digest(*CACHE_CODE),
    }
    prepare_resumable_dir(store.shards_dir, fingerprint)
    table = pd.read_parquet(cfg.split_path)
    table = table[table["split"].isin(cfg.splits)]
    db_files = {p.name.removesuffix(".db"): p for p in roots.db_files}
    jobs = plan_jobs(table, db_files, store, cfg)
    skipped = table["log_name"].nunique() - len(jobs)
    if skipped:
        log.info("cache: %d log(s) already complete, skipped", skipped)
    run_tasks(
        run_job,
        jobs,
        executor,
        workers,
        "cache",
        context=(roots.maps_root, data.maps_version, cfg),
        keys=[j.log_name for j in jobs],
        ledger=store.root / TASK_LEDGER_FILE,
        unit="log",
    )
    return write_summary(store, len(table))


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params file")
    p.add_argument("--workers", type=int, default=None, help="log-parallel processes (default: cache.workers)")


def run(args: argparse.Namespace) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(message)s")
    cfg = load_section(FeatureConfig, "cache", args.params)
    data = load_section(DataConfig, "data", args.params)
    try:
        summary = build_cache(cfg, data, args.workers or cfg.workers, load_executor_config(args.params))
    except TaskFailuresError as err:
        print(f"cafe-ad cache: {err}", file=sys.stderr)
        return 1
    print(
        f"cache: {summary.samples_built} samples built, {summary.samples_failed} failed, "
        f"{summary.shards} shards in {cfg.out_dir}"
    )
    return 0
