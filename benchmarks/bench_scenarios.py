"""Benchmark of the scenario stages: extract throughput per core, peak RSS vs logs, split on 1M rows.

    .venv/bin/python benchmarks/bench_scenarios.py [--root SYNTH_ROOT] [--logs 2 8] [--rows 1000000]

Without ``--root`` it writes logs with the test builder (tests/support/scenario_logs.py): 20 Hz,
``--frames`` frames, every other frame tagged, ``--objects`` boxes per frame. Extract runs with one
worker so the figure is per core; peak RSS is measured in a fresh process per log count.
"""

from __future__ import annotations

import argparse
import dataclasses
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def _make_logs(folder: Path, n: int, frames: int, objects: int) -> None:
    from tests.support.scenario_logs import Box, write_log

    rng = np.random.default_rng(0)
    types = ["stationary", "high_magnitude_speed", "near_multiple_pedestrians", "changing_lane"]
    for i in range(n):
        boxes = [
            Box(
                f,
                str(rng.choice(["vehicle", "pedestrian", "bicycle", "traffic_cone"])),
                float(rng.uniform(-70, 70)),
                float(rng.uniform(-30, 30)),
            )
            for f in range(frames)
            for _ in range(objects)
        ]
        tags = {f: [types[f % len(types)]] for f in range(0, frames, 2)}
        write_log(
            folder / f"bench-{i:03d}.db",
            n_frames=frames,
            n_scenes=max(6, frames // 400),
            tags=tags,
            objects=boxes,
            speed=8.0,
        )


def _extract(root: Path, out: Path, workers: int) -> tuple[float, int]:
    from cafe_ad.cli import main
    from tests.support.scenario_logs import write_params

    glob = "nuplan-v1.1/splits/*/*.db" if (root / "nuplan-v1.1").exists() else "**/*.db"
    p = write_params(out / "params.yaml", root, extract={"workers": workers})
    import yaml

    doc = yaml.safe_load(p.read_text())
    doc["data"]["db_glob"] = glob
    p.write_text(yaml.safe_dump(doc))
    t0 = time.perf_counter()
    assert main(["extract", "--params", str(p), "--out-root", str(out)]) == 0
    dt = time.perf_counter() - t0
    return dt, int(pd.read_parquet(out / "data/scenarios/scenarios.parquet", columns=["token"]).shape[0])


def _steady_state(root: Path) -> tuple[int, float]:
    """Per-log work alone (read, descriptors, Arrow rows) in this process, one core, after the
    maps of every location are loaded once: the rate a large root sees, start-up amortised."""
    from cafe_ad.config import load_section
    from cafe_ad.nuplan.log_reader import LogDB
    from cafe_ad.scenarios.config import ExtractConfig
    from cafe_ad.scenarios.route_map import route_map_for
    from cafe_ad.stages.extract import _read_one

    cfg = load_section(ExtractConfig, "extract").descriptors
    maps = str(root / "maps")
    dbs = sorted(root.rglob("*.db"))
    for db in dbs:  # warm the per-worker map cache (one load per location)
        with LogDB(db) as log:
            route_map_for(maps, log.log.map_version, "nuplan-maps-v1.0")
    t0 = time.perf_counter()
    n = sum(_read_one((cfg, maps, "nuplan-maps-v1.0"), db).scenarios.num_rows for db in dbs)
    return n, time.perf_counter() - t0


def _rss_child(root: Path, n_logs: int) -> None:
    """Run in a child: extract the first n logs, print peak RSS (MiB) of this process."""
    import shutil

    with tempfile.TemporaryDirectory() as tmp:
        sub = Path(tmp) / "root" / "nuplan-v1.1" / "splits" / "mini"
        sub.mkdir(parents=True)
        for db in sorted(root.rglob("*.db"))[:n_logs]:
            (sub / db.name).symlink_to(db)
        if (root / "maps").exists():
            (Path(tmp) / "root" / "maps").symlink_to(root / "maps")
        _extract(Path(tmp) / "root", Path(tmp), workers=1)
        shutil.rmtree(sub)
    print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)


def _bench_split(rows: int) -> float:
    from cafe_ad.scenarios.config import FilterConfig, SplitConfig
    from cafe_ad.scenarios.split import make_split

    rng = np.random.default_rng(0)
    types = np.array([f"type_{i:02d}" for i in range(70)], dtype=object)
    p = 1.0 / np.arange(1, 71) ** 1.5
    md = pd.DataFrame(
        {
            "token": np.char.mod("%016x", rng.permutation(rows * 4)[:rows]).astype(object),
            "log_name": np.char.mod("log-%04d", rng.integers(0, 1500, rows)).astype(object),
            "map_name": "us-nv-las-vegas-strip",
            "timestamp_us": np.arange(rows, dtype=np.int64),
            "scenario_type": rng.choice(types, rows, p=p / p.sum()),
        }
    )
    cfg = SplitConfig(
        seed=0,
        train_size=100_000,
        token_list=None,
        max_per_type=4000,
        test_log_fraction=0.1,
        val_log_fraction=0.05,
        test_covers_types=True,
        test_log_fraction_max=0.1,
        test_size=None,
        val_size=None,
        filter=FilterConfig(None, None, None, None, None),
    )
    t0 = time.perf_counter()
    make_split(md, cfg)
    t_sample = time.perf_counter() - t0
    listed = md["token"].sample(min(100_000, rows), random_state=0).tolist()
    t0 = time.perf_counter()
    make_split(md, dataclasses.replace(cfg, max_per_type=None), listed)
    return t_sample, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--root", type=Path, help="an existing data root (else logs are generated)")
    ap.add_argument("--logs", type=int, nargs="+", default=[1, 4])
    ap.add_argument("--frames", type=int, default=4000)
    ap.add_argument("--objects", type=int, default=20)
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--rss-child", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.rss_child is not None:
        _rss_child(args.root, args.rss_child)
        return
    with tempfile.TemporaryDirectory() as tmp:
        root = args.root
        if root is None:
            root = Path(tmp) / "gen"
            (root / "nuplan-v1.1/splits/mini").mkdir(parents=True)
            t0 = time.perf_counter()
            _make_logs(root / "nuplan-v1.1/splits/mini", max(args.logs), args.frames, args.objects)
            print(
                f"generated {max(args.logs)} logs x {args.frames} frames x {args.objects} boxes "
                f"in {time.perf_counter() - t0:.1f} s"
            )
        out = Path(tmp) / "out"
        out.mkdir()
        dt, n = _extract(root, out, workers=1)
        print(
            f"extract stage, 1 worker: {n} scenario rows in {dt:.2f} s = {n / dt:.0f} scenarios/s per core "
            "(everything: imports, maps, Parquet, stats, plot)"
        )
        n, dt = _steady_state(root)
        print(
            f"extract per-log work, 1 core: {n} scenario rows in {dt:.2f} s = {n / dt:.0f} scenarios/s per core "
            "(reading + descriptors; start-up and map loading amortised)"
        )
        for k in args.logs:
            rss = subprocess.run(
                [sys.executable, __file__, "--root", str(root), "--rss-child", str(k)],
                capture_output=True,
                text=True,
                check=True,
            ).stdout.split()[-1]
            print(f"peak RSS, extract of {k} log(s), 1 worker: {float(rss):.0f} MiB")
    t_sample, t_list = _bench_split(args.rows)
    print(f"split of {args.rows} rows: {t_sample:.2f} s (uniform + per-type cap), {t_list:.2f} s (100k token list)")


if __name__ == "__main__":
    main()
