"""Feature-cache figures: features built per second per core, bytes per sample on disk, and
samples per second delivered by the DataLoader (2 workers, batch 32), and the time a reader spends
per kept sample when a curated split keeps one token in three (its reader decodes whole row groups).

World: the synthetic road + logs of tests/support/feature_world.py (a real synthetic root works the
same through the cache stage). Run: ``.venv/bin/python benchmarks/bench_features.py [--frames N]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from torch.utils.data import DataLoader

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cafe_ad.features.builder import MapContext, build_log_samples  # noqa: E402
from cafe_ad.features.dataset import ShardedFeatureDataset, collate_samples  # noqa: E402
from cafe_ad.features.map_features import MapPolylines  # noqa: E402
from cafe_ad.features.store import FeatureStore, write_shard  # noqa: E402
from cafe_ad.nuplan.map_api import MapAPI  # noqa: E402
from tests.support import feature_world as w  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=1200, help="20 Hz frames per log")
    ap.add_argument("--logs", type=int, default=2)
    ap.add_argument("--cost-map", action="store_true", help="also build the 600x600 cost map")
    args = ap.parse_args()
    cfg = w.feature_config()
    if args.cost_map:
        cfg = w.feature_config(cost_map={**cfg.cost_map.__dict__, "enabled": True})
    api = MapAPI(w.build_map())
    ctx = MapContext(api, MapPolylines.from_map(api, cfg.points_per_side))
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        store = FeatureStore(tmp / "cache")
        built = 0
        t_build = 0.0
        for i in range(args.logs):
            path = tmp / f"log-{i}.db"
            tokens = w.write_log(path, n_frames=args.frames, seed=i)
            rows = w.split_rows(path.stem, tokens[::2])  # every 10 Hz frame is a sample
            t0 = time.perf_counter()
            samples, failures = build_log_samples(path, rows, lambda _: ctx, cfg)
            t_build += time.perf_counter() - t0
            assert not failures, failures[:3]
            write_shard(store.shards_dir / f"{path.stem}-0000.parquet", samples, [], cfg.row_group_size)
            built += len(samples)
        disk = sum(p.stat().st_size for p in store.shard_paths())
        print(
            f"build: {built} samples in {t_build:.2f} s on 1 core = {built / t_build:.1f} samples/s/core "
            f"(cost map {'on' if args.cost_map else 'off'})"
        )
        print(f"disk: {disk / built / 1024:.1f} KiB/sample ({disk / 2**20:.1f} MiB total, zstd)")
        ds = ShardedFeatureDataset(store, seed=cfg.seed, shuffle=True)
        dl = DataLoader(ds, batch_size=32, num_workers=2, collate_fn=collate_samples, persistent_workers=False)
        for epoch in range(2):  # epoch 0 includes worker start-up
            ds.set_epoch(epoch)
            t0, n = time.perf_counter(), 0
            for batch in dl:
                n += batch.batch_size
            dt = time.perf_counter() - t0
            print(
                f"loader epoch {epoch}: {n} samples in {dt:.2f} s = {n / dt:.0f} samples/s "
                f"({n / dt / 32:.1f} batches/s of 32, 2 workers)"
            )
        _curated_read(store)


def _curated_read(store: FeatureStore, keep_every: int = 3) -> None:
    """One process, no loader: an epoch of every sample, then of one token in ``keep_every``."""
    every = ShardedFeatureDataset(store, seed=0, shuffle=True)
    tokens = [s.meta.token for s in every]
    kept = ShardedFeatureDataset(store, seed=0, shuffle=True, tokens=frozenset(tokens[::keep_every]))
    for name, ds in (("every sample", every), (f"1 token in {keep_every}", kept)):
        t0 = time.perf_counter()
        n = sum(1 for _ in ds)
        dt = time.perf_counter() - t0
        print(f"read ({name}): {n} samples in {dt:.2f} s = {1e3 * dt / n:.2f} ms per kept sample, 1 process")


if __name__ == "__main__":
    main()
