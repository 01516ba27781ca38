"""Analysis kernels: bootstrap intervals, relevant sets + Jaccard, pruning trace composition.

Prints wall-clock figures (no assertions): ``python benchmarks/bench_analysis.py``.
"""

from __future__ import annotations

import time

import numpy as np

from cafe_ad.analysis.bootstrap import mean_ci
from cafe_ad.analysis.pruning import LayerCapture, trace_from_captures
from cafe_ad.analysis.relevance import jaccard_matrix, relevant_mask

REPEATS = 5


def timed(fn) -> float:
    best = float("inf")
    for _ in range(REPEATS):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def main() -> None:
    rng = np.random.default_rng(0)
    x = rng.uniform(size=280)  # one Test14 split
    print(f"bootstrap mean CI, n=280, 2000 resamples: {1e3 * timed(lambda: mean_ci(x, 2000, 0.95, rng)):.1f} ms")
    c = rng.normal(size=(50, 128))  # 50 types x 128 channels (paper sizes)
    print(
        f"relevant sets x 5 quantiles + Jaccard, 50 types x 128 ch: "
        f"{1e3 * timed(lambda: [jaccard_matrix(relevant_mask(c, q)) for q in (0.5, 0.6, 0.7, 0.8, 0.9)]):.2f} ms"
    )
    b, sizes = 32, (48, 150, 5)
    n = 1 + sum(sizes)
    k1 = [int(np.ceil(0.9 * s)) for s in sizes]
    cap1 = LayerCapture(
        1,
        rng.random((b, n)),
        np.zeros((b, n), bool),
        tuple(np.argsort(-rng.random((b, s)), axis=1)[:, :k] for s, k in zip(sizes, k1)),
    )
    n2 = 1 + sum(k1)
    k2 = [int(np.ceil(0.9 * s)) for s in k1]
    cap2 = LayerCapture(
        3,
        rng.random((b, n2)),
        np.zeros((b, n2), bool),
        tuple(np.argsort(-rng.random((b, s)), axis=1)[:, :k] for s, k in zip(k1, k2)),
    )
    print(
        f"pruning trace, batch 32, paper token counts, 2 layers: "
        f"{1e3 * timed(lambda: trace_from_captures([cap1, cap2], sizes)):.2f} ms"
    )


if __name__ == "__main__":
    main()
