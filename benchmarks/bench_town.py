"""Timing of the synthetic towns: build, map conversion, segment index and projection (prints figures).

Run: .venv/bin/python benchmarks/bench_town.py [--params params.yaml] [--points 10000]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from cafe_ad.synth.town import SITES, build_town, load_town_config
from cafe_ad.synth.town.to_map import network_to_map


def _timed(fn, *args, **kwargs):
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", type=Path, default=Path("params.yaml"))
    ap.add_argument("--points", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    cfg = load_town_config(args.params)
    rng = np.random.default_rng(args.seed)
    for loc in sorted(SITES):
        net, t_build = _timed(build_town, loc, args.seed, cfg)
        _, t_map = _timed(network_to_map, net, SITES[loc].map.version)
        n_conn = sum(l.is_connector for l in net.lanes.values())
        _, t_index = _timed(lambda: net.segments)  # noqa: B023 (called at once, inside the iteration)
        ids = np.array(sorted(net.lanes))
        pick = rng.choice(ids, args.points)
        pts = np.array([net.lanes[i].pose_at(rng.uniform(0, net.lanes[i].length)) for i in pick])
        pts[:, :2] += rng.normal(0.0, 0.5, (args.points, 2))
        proj, t_proj = _timed(net.project, pts[:, :2], 3.0, pts[:, 2], 0.5)
        print(
            f"{loc}: {len(net.lanes) - n_conn} lanes, {n_conn} connectors, "
            f"{len(net.intersections)} intersections | build {t_build * 1e3:.0f} ms, "
            f"to_map {t_map * 1e3:.0f} ms, segment index {t_index * 1e3:.0f} ms, "
            f"project {args.points} pts {t_proj * 1e3:.0f} ms ({proj.valid.mean():.1%} found)"
        )


if __name__ == "__main__":
    main()
