"""Metric computation time per 15-s scenario (149 frames, ~40 tracks per frame) on a small map.

Run: .venv/bin/python benchmarks/bench_metrics.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cafe_ad.sim.metrics import compute_metrics  # noqa: E402
from tests.sim.metric_fixtures import LANE1_Y, VEHICLE, metrics_config, network, scenario, straight_ego, tracks  # noqa: E402

FRAMES, TRACKS, REPEATS = 149, 40, 5


def main() -> None:
    api, cfg = network(), metrics_config()
    rng = np.random.default_rng(0)
    ego = straight_ego(2.0, 0.6, FRAMES)
    x0 = rng.uniform(-10, 110, TRACKS)
    y0 = rng.uniform(0, 7, TRACKS)
    v = rng.uniform(0, 3, TRACKS)
    rows = [
        (f, f"t{k}", VEHICLE, x0[k] + v[k] * f * 0.1, y0[k], 0.0, v[k]) for f in range(FRAMES) for k in range(TRACKS)
    ]
    trace = scenario(ego, tracks(rows), expert_xy=np.column_stack([np.linspace(2, 100, 150), np.full(150, LANE1_Y)]))
    compute_metrics(trace, api, cfg)  # warm the per-map lane index
    times = []
    for _ in range(REPEATS):
        t = time.perf_counter()
        compute_metrics(trace, api, cfg)
        times.append(time.perf_counter() - t)
    print(
        f"metrics per scenario ({FRAMES} frames, {TRACKS} tracks/frame): "
        f"median {1000 * np.median(times):.1f} ms, min {1000 * min(times):.1f} ms over {REPEATS} runs"
    )


if __name__ == "__main__":
    main()
