"""ego_progress_along_expert_route and ego_is_making_progress on constructed drives."""

from __future__ import annotations

import numpy as np
import pytest

from cafe_ad.sim.metrics import compute_metrics
from cafe_ad.sim.metrics.context import MetricContext
from cafe_ad.sim.metrics.progress import per_frame_progress, progress_ratio, route_blocks
from tests.sim.metric_fixtures import LANE1_Y, metrics_config, network, scenario, straight_ego


@pytest.fixture(scope="module")
def api():
    return network()


def _expert(x0, x1, n=31, y=LANE1_Y):
    return np.column_stack([np.linspace(x0, x1, n), np.full(n, y)])


def test_half_the_expert_distance(api):
    ego = straight_ego(5.0, 10.0, 31)  # 5 -> 35 m
    m = compute_metrics(scenario(ego, expert_xy=_expert(5.0, 65.0)), api, metrics_config())
    assert m["ego_progress_along_expert_route"].score == pytest.approx(0.5)
    assert m["ego_is_making_progress"].score == 1.0


def test_expert_below_threshold_scores_one(api):
    ego = straight_ego(5.0, 0.0, 31)
    m = compute_metrics(scenario(ego, expert_xy=_expert(5.0, 6.5)), api, metrics_config())
    assert m["ego_progress_along_expert_route"].score == 1.0


def test_standing_still_is_not_making_progress(api):
    ego = straight_ego(5.0, 0.0, 31)
    m = compute_metrics(scenario(ego, expert_xy=_expert(5.0, 95.0)), api, metrics_config())
    assert m["ego_progress_along_expert_route"].score == pytest.approx(2.0 / 90.0)
    assert m["ego_is_making_progress"].score == 0.0


def test_progress_across_roadblocks_and_a_skipped_one(api):
    ctx = MetricContext(scenario(straight_ego(5.0, 0.0, 2), expert_xy=_expert(5.0, 100.0)), api, metrics_config())
    blocks = route_blocks(api, ctx.index, ctx.expert_route)
    assert len(blocks) == 3  # roadblock 100, connector 300, roadblock 200
    dense = _expert(5.0, 100.0) + [664_000.0, 3_997_000.0]
    assert per_frame_progress(blocks, dense).sum() == pytest.approx(95.0)
    # jumping from x=40 straight to x=80 skips the intersection roadblock
    jump = np.array([[40.0, LANE1_Y], [80.0, LANE1_Y]]) + [664_000.0, 3_997_000.0]
    assert per_frame_progress(blocks, jump).sum() == pytest.approx(40.0)


def test_ratio_rules():
    assert progress_ratio(-3.0, 50.0, 2.0) == 0.0
    assert progress_ratio(-1.0, 50.0, 2.0) == pytest.approx(2.0 / 50.0)
    assert progress_ratio(80.0, 50.0, 2.0) == 1.0
