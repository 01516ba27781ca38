"""The ``hard`` strategy's proxy: a planner's closed-loop score on a seeded pool of training
candidates, simulated through ``cafe_ad.sim.evaluation.simulate_table`` (the code path the mine
stage ranks Test14-hard's pool with), and what it cost.

The proxy is the expensive part of curation (one closed-loop simulation per scored scenario;
the strategies themselves are vectorised table operations), so its cost is measured apart:
CPU seconds of this process and of its finished simulation workers, wall seconds, scenarios
scored and failed. A candidate outside the pool, on a log whose map does not load, or whose
simulation failed, gets NaN (the ``hard`` strategy weighs it 1, as any unscored row).
"""

from __future__ import annotations

import logging
import resource
import time
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from cafe_ad.curation.config import HardConfig
from cafe_ad.curation.manifest import ProxyCost
from cafe_ad.outputs import SCENARIO_KEY, TOKEN

log = logging.getLogger(__name__)


def _cpu_seconds() -> float:
    """CPU time of this process plus its reaped children (the simulation pool's workers)."""
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + kids.ru_utime + kids.ru_stime


def proxy_scores(
    pool: pd.DataFrame,
    in_pool: np.ndarray,
    cfg: HardConfig,
    params: Path,
    root: Path,
    logs_with_map: Sequence[str],
) -> tuple[np.ndarray, ProxyCost]:
    """(N,) float proxy score per candidate (NaN = not scored) and the cost.

    ``pool``: the training candidates (token, log_name, scenario_type, ...); ``in_pool``: (N,) bool,
    the rows to score (``curate.proxy_pool``); ``logs_with_map``: logs whose map loads (extract's
    ``map_available``): only their scenarios can be simulated.
    """
    from cafe_ad.sim.evaluation import simulate_table  # the simulator stack: only when the proxy runs

    want = np.asarray(in_pool, bool) & pool["log_name"].isin(list(logs_with_map)).to_numpy()
    no_map = int(np.asarray(in_pool, bool).sum() - want.sum())
    rows = pool.loc[want, list(SCENARIO_KEY)].reset_index(drop=True)
    cpu0, wall0 = _cpu_seconds(), time.perf_counter()
    if len(rows):
        scored = simulate_table(
            rows, cfg.planner, cfg.observation, "curate", cfg.workers, params, progress=False, out_root=root
        )
    else:
        scored = pd.DataFrame({TOKEN: [], "status": [], "score": []})
    cpu_s, wall_s = _cpu_seconds() - cpu0, time.perf_counter() - wall0
    ok = scored[scored["status"] == "ok"].drop_duplicates(TOKEN).set_index(TOKEN)["score"].astype(float)
    score = np.array(pool[TOKEN].map(ok), dtype=np.float64)  # a writable copy
    score[~want] = np.nan
    good = score[np.isfinite(score)]
    cost = ProxyCost(
        planner=cfg.planner,
        observation=cfg.observation,
        pool=int(np.asarray(in_pool, bool).sum()),
        scored=int(len(good)),
        failed=int((scored["status"] != "ok").sum()),
        no_map=no_map,
        hard=int((good < cfg.hard_below).sum()),
        cpu_s=float(cpu_s),
        wall_s=float(wall_s),
        mean_score=float(good.mean()) if len(good) else None,
    )
    log.info("hard proxy: %d scored (%d failed) in %.1f CPU s, %d hard", cost.scored, cost.failed, cpu_s, cost.hard)
    return score, cost
