"""Synthetic-world speed and memory: seconds of log per CPU-second, default-profile wall time,
and peak RSS against the number of logs (flat memory = streaming works).

    .venv/bin/python benchmarks/bench_synth.py [--rss-logs 3 6 12] [--skip-profile]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PARAMS = Path(__file__).resolve().parents[1] / "params.yaml"


def _cfg(**kw):
    from cafe_ad.synth.config import load_synth_config

    return dataclasses.replace(load_synth_config(PARAMS), **kw)


def log_seconds_per_cpu_second(n_logs: int) -> dict:
    """One core: simulate + tag + write n logs (towns built first, not counted)."""
    from cafe_ad.synth import generator as g

    cfg = _cfg(logs=n_logs, workers=1)
    plans = g.plan_logs(cfg)
    for p in plans:  # warm the per-town caches
        g._town(p.location, cfg.seed, cfg.town, cfg.sim(), cfg.tags.lead.lane_path_depth)
    with tempfile.TemporaryDirectory() as d:
        c0 = time.process_time()
        frames = 0
        for p in plans:
            rec, tags = g.simulate(cfg, p)
            g.write_recording(Path(d) / f"{p.name}.db", rec, tags, p.date, cfg.naming.lidar_offset_us)
            frames += rec.num_frames
        cpu = time.process_time() - c0
    return {
        "logs": n_logs,
        "log_seconds": frames * 0.05,
        "cpu_seconds": round(cpu, 2),
        "log_seconds_per_cpu_second": round(frames * 0.05 / cpu, 1),
    }


def stage_wall_time() -> dict:
    with tempfile.TemporaryDirectory() as d:
        t0 = time.time()
        subprocess.run(
            [sys.executable, "-m", "cafe_ad.cli", "synth", "--params", str(PARAMS), "--out", d, "--no-progress"],
            check=True,
            stdout=subprocess.DEVNULL,
        )
        return {"default_profile_wall_s": round(time.time() - t0, 1)}


def _rss_child(n: int) -> None:
    from cafe_ad.synth.generator import generate

    with tempfile.TemporaryDirectory() as d:
        s = generate(Path(d), _cfg(logs=n, workers=1), progress=False)
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps({"logs": n, "peak_rss_mib": round(peak_mib, 1), "tags": sum(s["tag_histogram"].values())}))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cpu-logs", type=int, default=3)
    ap.add_argument("--rss-logs", type=int, nargs="*", default=[3, 6, 12])
    ap.add_argument("--skip-profile", action="store_true")
    ap.add_argument("--_rss", type=int, default=None, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a._rss is not None:
        _rss_child(a._rss)
        return
    print(json.dumps(log_seconds_per_cpu_second(a.cpu_logs)))
    if not a.skip_profile:
        print(json.dumps(stage_wall_time()))
    for n in a.rss_logs:
        out = subprocess.run([sys.executable, __file__, "--_rss", str(n)], check=True, capture_output=True, text=True)
        print(out.stdout.strip().splitlines()[-1])


if __name__ == "__main__":
    main()
