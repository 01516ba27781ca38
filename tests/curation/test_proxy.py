"""The ``hard`` proxy: PDM-Closed's CLS-NR on the pool's scenarios through the evaluation code path,
NaN elsewhere, and its cost counted (the simulator tests' world: a map root and a straight drive)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import yaml

from cafe_ad.config import read_yaml
from cafe_ad.curation.config import HardConfig
from cafe_ad.curation.proxy import proxy_scores
from tests.sim import world
from tests.sim.test_metrics_log_replay import N_FRAMES, _straight
from tests.support.feature_world import PARAMS

ANCHOR, LATE = 60, 80  # frames (20 Hz)


def test_proxy_scores_the_pool_on_logs_with_a_map(tmp_path):
    data = tmp_path / "nuplan"
    world.write_root(data / "maps")
    db = data / "nuplan-v1.1" / "splits" / "trainval" / "straight.db"
    db.parent.mkdir(parents=True)
    frames = world.write_log(db, _straight(N_FRAMES))
    params = read_yaml(PARAMS)
    params["data"].update(nuplan_root=None, synthetic_root=str(data))
    params["scenario"]["duration_s"] = 6.0  # a short drive: the proxy's path, not long drives, is under test
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    pool = pd.DataFrame(
        {
            "token": [frames[ANCHOR], frames[LATE], "00000000000000aa"],
            "log_name": ["straight", "straight", "elsewhere"],
            "scenario_type": ["high_magnitude_speed"] * 3,
        }
    )
    cfg = HardConfig(
        hard_below=0.5, weight=4.0, proxy_pool=2, planner="pdm_closed", observation="nonreactive", workers=1
    )
    in_pool = np.array([True, False, True])  # the third's log has no map: not simulated
    score, cost = proxy_scores(pool, in_pool, cfg, tmp_path / "params.yaml", tmp_path, ["straight"])
    assert 0.0 <= score[0] <= 1.0 and np.isnan(score[1:]).all()
    assert (cost.pool, cost.scored, cost.failed, cost.no_map) == (2, 1, 0, 1)
    assert cost.hard == int(score[0] < 0.5) and cost.mean_score == score[0]
    assert cost.cpu_s > 0 and cost.wall_s > 0
