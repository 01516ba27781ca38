"""``cafe-ad cache [--workers N]``: build the feature cache (Parquet shards + index + summary).

Work unit: one log. Its split rows (sorted by time, then token) are cut into shards of
``cache.shard_size``; shard k of a log is ``shards/<log_name>-<k:04d>.parquet`` and holds the
samples of rows [k * shard_size, (k + 1) * shard_size) that built (failures are recorded in the
shard's metadata). A shard is complete iff its final name exists, so a rerun builds only the
missing shards. At the end ``index.parquet`` (one row per sample) and ``summary.json`` (DVC
metrics: counts, failures by reason, bytes per sample) are rewritten from the shards.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import logging
from collections import Counter
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Optional

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
from tqdm import tqdm

from cafe_ad.config import DEFAULT_PARAMS, load_section
from cafe_ad.features.builder import MapContext, build_log_samples, requests_by_log
from cafe_ad.features.config import FeatureConfig
from cafe_ad.features.map_features import MapPolylines
from cafe_ad.features.store import FeatureStore, SampleFailure, write_shard
from cafe_ad.io import atomic_path, prepare_resumable_dir, source_digest, write_json
from cafe_ad.nuplan.map_io import load_map
from cafe_ad.nuplan.roots import DataConfig, resolve_roots

log = logging.getLogger(__name__)

SUMMARY_FILE = "summary.json"
FAILURES_FILE = "failures.parquet"
REASON_CHARS = 80  # failures are grouped in the summary by the first characters of the reason


@dataclass(frozen=True)
class ShardJob:
    """One log's missing shards: which rows of its requests go to which shard path."""

    log_name: str
    db_path: Optional[Path]
    requests: pd.DataFrame
    shards: tuple[tuple[int, Path], ...]  # (k, path): rows [k * size, (k + 1) * size)


def shard_path(store: FeatureStore, log_name: str, k: int) -> Path:
    return store.shards_dir / f"{log_name}-{k:04d}.parquet"


def plan_jobs(table: pd.DataFrame, db_files: dict[str, Path], store: FeatureStore, cfg: FeatureConfig) -> list[ShardJob]:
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


def run_job(job: ShardJob, maps_root: Path, maps_version: str, cfg: FeatureConfig) -> tuple[str, int, int]:
    """Build and write one log's missing shards; returns (log, built, failed)."""
    built = failed = 0
    maps = _map_provider(maps_root, maps_version, cfg.points_per_side)
    for k, path in job.shards:
        rows = job.requests.iloc[k * cfg.shard_size : (k + 1) * cfg.shard_size]
        if job.db_path is None:
            samples, failures = [], [SampleFailure(str(t), f"log {job.log_name} not found under the data root")
                                     for t in rows["token"]]
        else:
            samples, failures = build_log_samples(job.db_path, rows, maps, cfg)
        for f in failures:
            log.warning("cache: skipped sample %s of %s: %s", f.token, job.log_name, f.reason)
        write_shard(path, samples, failures, cfg.row_group_size)
        built, failed = built + len(samples), failed + len(failures)
    return job.log_name, built, failed


def _results(jobs: list[ShardJob], workers: int, maps_root: Path, version: str, cfg: FeatureConfig) -> Iterator:
    if workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            yield job, run_job(job, maps_root, version, cfg)
        return
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(run_job, job, maps_root, version, cfg): job for job in jobs}
        for fut in as_completed(futures):
            yield futures[fut], fut.result()


def write_summary(store: FeatureStore, requested: int) -> dict:
    """Rewrite index.parquet, failures.parquet and summary.json from the shards."""
    store.write_index()
    meta = pq.read_table(store.root / "index.parquet", columns=["split"]).to_pandas()
    failures = store.failures()
    with atomic_path(store.root / FAILURES_FILE) as tmp:
        pq.write_table(pa.table({"token": [f.token for f in failures], "reason": [f.reason for f in failures]},
                                schema=pa.schema([("token", pa.string()), ("reason", pa.string())])), tmp)
    shard_bytes = sum(p.stat().st_size for p in store.shard_paths())
    built = len(meta)
    summary = {
        "samples_requested": requested,
        "samples_built": built,
        "samples_failed": len(failures),
        "failures_by_reason": dict(sorted(Counter(f.reason[:REASON_CHARS] for f in failures).items())),
        "samples_by_split": {str(k): int(v) for k, v in sorted(meta["split"].value_counts().items())},
        "shards": len(store.shard_paths()),
        "shard_bytes": shard_bytes,
        "bytes_per_sample": shard_bytes / built if built else 0.0,
    }
    write_json(store.root / SUMMARY_FILE, summary)
    return summary


def build_cache(cfg: FeatureConfig, data: DataConfig, workers: int) -> dict:
    """The whole stage: plan, build the missing shards in parallel, summarise."""
    roots = resolve_roots(data)
    store = FeatureStore(Path(cfg.out_dir))
    # Shards are reused on a rerun only if they were built from the same config and split.
    fingerprint = {"cache": {k: v for k, v in dataclasses.asdict(cfg).items() if k != "workers"},
                   "split_md5": hashlib.md5(Path(cfg.split_path).read_bytes()).hexdigest(),
                   "logs": sorted(p.name for p in roots.db_files),
                   "code": source_digest("cafe_ad.features", "cafe_ad.nuplan")}
    prepare_resumable_dir(store.shards_dir, fingerprint)
    table = pd.read_parquet(cfg.split_path)
    table = table[table["split"].isin(cfg.splits)]
    db_files = {p.name.removesuffix(".db"): p for p in roots.db_files}
    jobs = plan_jobs(table, db_files, store, cfg)
    skipped = table["log_name"].nunique() - len(jobs)
    if skipped:
        log.info("cache: %d log(s) already complete, skipped", skipped)
    todo = sum(min(len(j.requests), len(j.shards) * cfg.shard_size) for j in jobs)
    with tqdm(total=todo, desc="cache", unit="sample") as bar:
        for job, (_log, built, failed) in _results(jobs, workers, roots.maps_root, data.maps_version, cfg):
            bar.update(built + failed)
    return write_summary(store, len(table))


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params file")
    p.add_argument("--workers", type=int, default=None, help="log-parallel processes (default: cache.workers)")


def run(args: argparse.Namespace) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(message)s")
    cfg = load_section(FeatureConfig, "cache", args.params)
    data = load_section(DataConfig, "data", args.params)
    summary = build_cache(cfg, data, args.workers or cfg.workers)
    print(f"cache: {summary['samples_built']} samples built, {summary['samples_failed']} failed, "
          f"{summary['shards']} shards in {cfg.out_dir}")
    return 0
